"""Pure core of los_robot_sim (numpy; no rclpy)."""

from los_robot_sim.core.kinematics import RobotKinematics, RobotState

__all__ = ["RobotKinematics", "RobotState"]
