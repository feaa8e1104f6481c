automaton Heater {
  var x: real = 20
  initial mode Off {
    invariant abs(x, 20) <= 2
  }
}
