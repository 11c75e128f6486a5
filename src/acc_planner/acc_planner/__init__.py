"""Full-speed-range ACC planner (ROS-free core + node)."""
