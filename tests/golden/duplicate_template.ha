template Robot(id: int) { initial mode Idle {} }
template Robot(id: int) { initial mode Busy {} }
