// Box transport with messages (thesis §4.6, M2), a discrete abstraction, P pairs of robots.
//
// Each pair is examples/box_transport.ha without positions: docking (A -> W) and
// losing contact (T -> L) happen whenever the robot likes, so every message
// interleaving of the thesis's protocol is explored. Channels hold up to K messages
// and each robot counts the messages it sent (up to S, then it stops sending).
// The P pairs carry P boxes independently, which multiplies the state space: a
// scalable workload with local data and queues for the explicit engine.

const P = 3           // pairs of robots
const K = 1           // channel capacity
const S = 2           // bound of the message counter

channel C12[P]: bool capacity K
channel C21[P]: bool capacity K

template Robot(out: chan, inp: chan, mine: label, theirs: label, begin: label) {
  var DockOk: bool = false      // the other robot is docked
  var LostBox: bool = false     // the other robot lost the box
  var ACKrecv: bool = false     // the other robot acknowledged our loss
  var sent: int[0..S] = 0       // messages sent since the last regrouping

  initial mode A {}
  mode W { invariant DockOk == false }
  mode T { invariant LostBox == false }
  mode L { invariant ACKrecv == false }

  edge A -> A when available(inp) do receive inp(DockOk)
  edge A -> W when sent < S do send out(true), sent := sent + 1
  edge W -> W when available(inp) do receive inp(DockOk)
  edge W -> T when DockOk == true sync begin
  edge T -> T when available(inp) and sent < S do receive inp(LostBox), send out(true), sent := sent + 1
  edge T -> L when sent < S do send out(true), sent := sent + 1
  edge T -> A when LostBox == true do sent := 0 sync theirs
  edge L -> L when available(inp) do receive inp(ACKrecv)
  edge L -> A when ACKrecv == true do sent := 0, DockOk := false, LostBox := false, ACKrecv := false sync mine
}

system {
  first[p in 0..P-1] = Robot(C12[p], C21[p], lost1[p], lost2[p], go[p])
  second[p in 0..P-1] = Robot(C21[p], C12[p], lost2[p], lost1[p], go[p])
}

check deadlock-free
