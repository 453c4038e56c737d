"""
The ROS 2 adapter; rclpy is imported here and nowhere else.

The planner node, its parameters, message conversions, the client and the main job.
"""
