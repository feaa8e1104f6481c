automaton Ball {
  var h: real = 10
  initial mode Falling {
    flow h' = -1
  }
  edge Falling -> Falling when h' < 0 and h <= 0
}
