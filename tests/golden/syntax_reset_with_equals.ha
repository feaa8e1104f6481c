automaton Counter {
  var n: int[0..3] = 0
  initial mode Count {}
  edge Count -> Count when n < 3 do n = n + 1
}
