automaton Lamp {
  initial mode Off {}
}
/* the On mode comes later
automaton Other { initial mode M {} }
