"""Drawing: rerun recordings and matplotlib C-space maps; the only modules that import rerun
or matplotlib."""
