automaton Lamp {
  initial mode Off {}
  mode On {}
  edge Off -> Onn
}
