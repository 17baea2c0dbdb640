"""Bring-up of the ROS 2 graph: the ``los_graph`` launcher and its graph monitor node."""
