// Test model that does not parse: an edge with two arrows (plugin tests).

automaton Broken {
  initial mode A {}
  mode B {}
  edge A -> -> B
}
