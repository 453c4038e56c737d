"""The files the planner reads and writes: ROS 2 parameter files (YAML) and path.json; the
only place YAML is parsed."""
