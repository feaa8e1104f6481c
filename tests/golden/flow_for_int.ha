automaton Counter {
  var n: int[0..3] = 0
  flow n' = 1
  initial mode Count {}
}
