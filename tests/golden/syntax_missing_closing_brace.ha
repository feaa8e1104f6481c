automaton Lamp {
  initial mode Off {
  mode On {}
}
