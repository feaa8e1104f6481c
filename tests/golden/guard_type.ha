automaton Heater {
  var x: real = 20
  initial mode Off {}
  mode On {}
  edge Off -> On when x - 19
}
