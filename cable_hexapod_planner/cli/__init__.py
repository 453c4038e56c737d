"""
The command line `cable-hexapod-planner`.

The entry point, the pose-token parser and the `check`, `plan` and `map` subcommands.
"""
