automaton Counter {
  var n: int = 0
  initial mode Count {}
}
