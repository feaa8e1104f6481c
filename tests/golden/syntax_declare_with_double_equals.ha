const N == 4
