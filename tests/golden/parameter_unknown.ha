// params: n=8
const N = 4
const gain = 1
automaton A { initial mode M {} }
