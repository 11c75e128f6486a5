"""Simulated electronic brake booster, HCU, vehicle and world (ROS-free core + plant node)."""
