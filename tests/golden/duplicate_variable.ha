automaton Lamp {
  var t: clock = 0
  var t: real = 0
  initial mode Off {}
}
