// Test model: a hand-over that can get stuck, and nothing here expects it.
//
// The giver hands a part over (label `hand`) or, holding it too long, drops it
// (label `drop`); then both robots stay in Stuck. Stuck Stuck is a sink of the
// mode graph, so the implicit deadlock-free property is violated: the plugin must
// fail it with the path to the sink. Used by tests/test_plugin.py.

automaton Giver {
  var t: clock = 0
  initial mode Hold { invariant t <= 2 }
  mode Give {}
  mode Stuck {}
  edge Hold -> Give when t >= 1 sync hand
  edge Give -> Hold do t := 0
  edge Hold -> Stuck when t >= 2 sync drop
}

automaton Taker {
  initial mode Wait {}
  mode Stuck {}
  edge Wait -> Wait sync hand
  edge Wait -> Stuck sync drop
}

check handed: reachable Giver.Give within 2
