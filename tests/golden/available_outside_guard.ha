channel c: bool
automaton A {
  initial mode Idle {
    invariant not available(c)
  }
}
