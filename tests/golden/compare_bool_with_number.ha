automaton Lamp {
  var lit: bool = false
  initial mode Off {}
  edge Off -> Off when lit == 1
}
