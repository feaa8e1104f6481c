template Robot(id: int) { initial mode Idle {} }
system {
  r[i in 1..3] = Robot(i)
  r[i in 3..4] = Robot(i)
}
