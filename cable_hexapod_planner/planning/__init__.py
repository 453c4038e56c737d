"""
From an atlas to a verified motion.

The search (A*, GBF, BFS), costs, path drawing and smoothing, verification, the cable path,
the planner and trajectory timing.
"""
