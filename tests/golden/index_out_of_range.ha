const N = 3
channel c[N]: bool
template Robot(id: int) {
  initial mode Idle {}
  edge Idle -> Idle do send c[id](true)
}
system {
  r[i in 1..N] = Robot(i)
}
