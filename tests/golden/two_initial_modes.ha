automaton Lamp {
  initial mode Off {}
  initial mode On {}
}
