automaton Heater {
  var x: real = 20
  initial mode Off {
    invariant x + 1
  }
}
