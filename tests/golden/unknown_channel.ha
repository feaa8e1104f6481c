channel ping: bool
automaton A {
  initial mode M {}
  edge M -> M do send pong(true)
}
