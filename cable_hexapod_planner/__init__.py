"""Wrench-feasible path planning for cable-driven hexapods (Bohigas, Manubens, Ros)."""
