template Robot(go: label) {
  initial mode Idle {}
  mode Moving {}
  edge Idle -> Moving sync go
  edge Moving -> Idle do send go(true)
}
system {
  r1 = Robot(start)
}
