// params: verbose=1
const verbose = false
automaton A { initial mode M {} }
