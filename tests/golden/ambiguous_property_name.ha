template Robot(id: int) {
  var x: real = 0
  initial mode Idle {}
}
system {
  r1 = Robot(1)
  r2 = Robot(2)
}
check always x >= 0 within 5
