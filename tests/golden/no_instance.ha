template Robot(id: int) { initial mode Idle {} }
