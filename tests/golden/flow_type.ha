automaton Heater {
  var x: real = 20
  var on: bool = false
  initial mode Off {
    flow x' = on
  }
}
