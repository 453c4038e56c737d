"""From an atlas to a verified motion: the search (A*, GBF, BFS), costs, path drawing and
smoothing, verification, the cable path, the planner and trajectory timing."""
