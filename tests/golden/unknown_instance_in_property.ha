template Worker(id: int) {
  var done: bool = false
  initial mode Idle {}
}
system {
  w[i in 1..2] = Worker(i)
}
check reachable w[3].done
