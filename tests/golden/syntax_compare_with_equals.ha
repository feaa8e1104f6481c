automaton Door {
  var open: bool = false
  initial mode Closed {}
  mode Opened {}
  edge Closed -> Opened when open = true
}
