automaton Counter {
  var n: int[5..1] = 3
  initial mode Count {}
}
