automaton Lamp {
  mode Off {}
  mode On {}
}
