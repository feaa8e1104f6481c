automaton Counter {
  var n: int[0..10] = 0
  var x: real = 0
  initial mode Count {}
  edge Count -> Count do n := x / 2
}
