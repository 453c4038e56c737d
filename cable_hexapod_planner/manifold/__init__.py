"""
The navigation manifold M = {x : F(x) = 0} (Eq. 13).

The contract the atlas talks to, the literal form of the paper and the well-conditioned form
the planner uses.
"""
