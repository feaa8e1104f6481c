const total = 2 * n
const n = 3
