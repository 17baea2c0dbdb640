"""Simulation without ROS: the offline simulator of one run and the batched Monte Carlo,
both one loop over the observer's core (pure: no rclpy)."""
