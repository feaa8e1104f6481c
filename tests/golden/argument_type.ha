template Robot(id: int, speed: real) { initial mode Idle {} }
system {
  r1 = Robot(1.5, 2)
}
