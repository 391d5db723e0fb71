"""Shared pytest fixtures: ``ros_env`` (own rclpy Context, leased ROS domain id; see ros_helpers)."""
from ros_helpers import ros_env  # noqa: F401  (pytest fixture for every test module)
