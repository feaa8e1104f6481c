automaton A {
  var x: real = 0
  initial mode Idle {
    invariant A.x >= 0
  }
}
