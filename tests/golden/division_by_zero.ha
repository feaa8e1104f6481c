const width = 0
automaton Heater {
  var x: real = 20
  initial mode Off {
    flow x' = x / width
  }
}
