// An edge without its arrow.
automaton Lamp {
  initial mode Off {}
  mode On {}
  edge Off On
}
