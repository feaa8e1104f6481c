automaton Heater {
  var x: real = 20
  initial mode Off {
    flow x' = if x > 20 then -1 else false
  }
}
