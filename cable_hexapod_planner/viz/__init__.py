"""
Drawing: rerun recordings and matplotlib C-space maps.

The only modules that import rerun or matplotlib.
"""
