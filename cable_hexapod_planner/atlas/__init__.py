"""Henderson's atlas (Sec. IV): polytope chart domains, charts, the spatial index and the
atlas that grows them over any Manifold; it knows nothing of cable robots."""
