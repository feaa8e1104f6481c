channel distance: real
automaton Sensor {
  var seen: bool = false
  initial mode Scan {}
  edge Scan -> Scan do send distance(seen)
}
