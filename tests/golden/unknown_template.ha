template Robot(id: int) {
  initial mode Idle {}
}
system {
  r1 = Robot(1)
  r2 = Robott(2)
}
