// params: N=2*4
const N = 4
automaton A { initial mode M {} }
