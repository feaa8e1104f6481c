channel count: int
automaton Listener {
  var heard: bool = false
  initial mode Wait {}
  edge Wait -> Wait when available(count) do receive count(heard)
}
