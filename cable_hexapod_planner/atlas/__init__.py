"""
Henderson's atlas (Sec. IV), knowing nothing of cable robots.

Polytope chart domains, charts, the spatial index and the atlas that grows them over any
Manifold.
"""
