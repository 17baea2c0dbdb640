"""Simulation without ROS: the offline simulator of one run and the batched Monte Carlo,
both one loop over the observer's core (pure: no rclpy), with the run metrics they record
(capture and LOS deviation, ``capture``; line distance, closest approach, RMSE, ``metrics``)
and the figures of a run (``run_plot``)."""
