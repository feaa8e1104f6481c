automaton Lamp {
  initial mode Off {}
}
check reachable Off within 2.5
