template Worker(id: int) {
  initial mode Idle {}
  mode Busy {}
  edge Idle -> Busy sync start[j]
}
system {
  w[i in 1..2] = Worker(i)
}
