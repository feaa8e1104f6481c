channel c[sqrt(4)]: bool
