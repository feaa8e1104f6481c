// M3 with messages (thesis §B.8.2): N robots push a box, and each robot keeps local state.
//
// A discrete-only variant of examples/cooperative_manipulation.ha for the explicit
// engine's benchmark: on docking a robot broadcasts "ready" (a broadcast channel gives
// each other robot its own queue), every robot counts the announcements it receives,
// and the all-party "all ready" jump needs every robot to have heard from all the others.
// Losing contact resets the counter. The positions are left out (no continuous state).

const N = 10
broadcast channel ready_c: bool
template Pusher(id: int) {
  var got: int[0..N] = 0
  var flag: bool = false
  initial mode Dock {}
  mode Wait {}
  mode Transport {}
  mode Lost {}
  edge Dock -> Wait do send ready_c(true)
  edge Dock -> Dock when available(ready_c) do receive ready_c(flag), got := got + 1
  edge Wait -> Wait when available(ready_c) do receive ready_c(flag), got := got + 1
  edge Wait -> Transport when got == N - 1 sync all_ready
  edge Transport -> Lost do got := 0
  edge Lost -> Dock sync all_lost
}
system {
  robot[i in 1..N] = Pusher(i)
}
check deadlock-free
