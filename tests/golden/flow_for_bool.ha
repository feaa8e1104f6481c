automaton Lamp {
  var lit: bool = false
  initial mode Off {
    flow lit' = 1
  }
}
