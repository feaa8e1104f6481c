automaton Lamp {
  var x: real = 0
  initial mode Off {
    invariant x >= 0 && x <= 1
  }
}
