const limit = 10
automaton Counter {
  var n: int[0..10] = 0
  initial mode Count {}
  edge Count -> Count when n < limit do limit := n
}
