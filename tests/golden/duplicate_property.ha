automaton Lamp {
  initial mode Off {}
  mode On {}
  edge Off -> On
}
check lit: reachable On
check lit: reachable Off
