"""
The files the planner reads and writes: ROS 2 parameter files (YAML) and path.json.

The only place YAML is parsed.
"""
