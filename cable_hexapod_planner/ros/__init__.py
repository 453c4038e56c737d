"""The ROS 2 adapter: the planner node, its parameters, message conversions, the client and
the main job; rclpy is imported here and nowhere else."""
