automaton Heater {
  var x: real = 20
  initial mode Off {
    flow x' = -0.1 * sqr(x)
  }
}
