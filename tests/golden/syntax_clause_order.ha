automaton Lamp {
  var t: clock = 0
  initial mode Off {}
  mode On {}
  edge Off -> On do t := 0 when t >= 1
}
