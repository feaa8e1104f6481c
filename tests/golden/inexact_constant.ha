const r = sqrt(2)
