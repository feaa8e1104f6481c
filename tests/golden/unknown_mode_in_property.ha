automaton Lamp {
  initial mode Off {}
  mode On {}
  edge Off -> On
}
check reachable Lamp.Onn
