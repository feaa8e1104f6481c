automaton Counter {
  var n: int[0..3] = 7
  initial mode Count {}
}
