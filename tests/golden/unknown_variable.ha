automaton Heater {
  var temp: real = 20
  initial mode Off {
    flow temp' = -0.1 * temperature
  }
}
