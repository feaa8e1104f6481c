automaton Tank {
  var level: real = 0
  initial mode Filling {
    flow level' = 2x
  }
}
