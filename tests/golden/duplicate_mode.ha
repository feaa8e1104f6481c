automaton Lamp {
  initial mode Off {}
  mode On {}
  mode Off {}
}
