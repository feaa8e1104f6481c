channel news: bool
template Listener(id: int) {
  var heard: bool = false
  initial mode Wait {}
  edge Wait -> Wait when available(news) do receive news(heard)
}
system {
  l[i in 1..2] = Listener(i)
}
