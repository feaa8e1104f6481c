const N = 3
const gain = 1
const N = 4
