channel ready: bool
automaton A {
  initial mode Idle {}
  mode Go {}
  edge Idle -> Go sync ready
}
