automaton Lamp {
  initial state Off {}
}
