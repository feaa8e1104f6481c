channel c: bool
broadcast channel c: int
