const N = 3
channel c[M]: bool
