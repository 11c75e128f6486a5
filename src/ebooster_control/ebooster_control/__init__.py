"""Inverse brake model and cascaded pressure-position controller (ROS-free cores + nodes)."""
