"""``python -m cable_hexapod_planner.cli``: the same as ``cable-hexapod-planner``."""

from .main import main

raise SystemExit(main())
