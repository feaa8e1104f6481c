automaton Lamp {
  initial mode Off {}
}
check deadlock-free expect passes
