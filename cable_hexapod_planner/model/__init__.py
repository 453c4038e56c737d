"""
The hexapod model, numpy only, read by every layer above.

Geometry, orientation, wrench feasibility (Eqs. 1-9), pose constraints (Eqs. 14-16) and
their parameters.
"""
