"""Workspace-wide test settings: DDS discovery never leaves the local host."""
import os

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
