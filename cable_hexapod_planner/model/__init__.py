"""The hexapod model: geometry, orientation, wrench feasibility (Eqs. 1-9), pose constraints
(Eqs. 14-16) and their parameters; numpy only, read by every layer above."""
