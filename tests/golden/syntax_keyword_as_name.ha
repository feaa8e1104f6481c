automaton Robot {
  var mode: int[0..2] = 0
  initial mode Idle {}
}
