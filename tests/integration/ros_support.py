"""rclpy-side helpers shared by the integration tests (support.py stays free of rclpy)."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray

from los_interfaces_py.conversions import time_to_ns
from los_interfaces_py.ros_params import qos_profile
from los_interfaces_py.topics import DIAGNOSTICS_QOS


class Diagnostics:
    """The latest /diagnostics key/values of one status name, as the probe hears them."""

    def __init__(self, probe, name: str, topic: str = "/diagnostics"):
        self.name, self.values, self.count, self.stamp_ns = name, {}, 0, -1
        self.subscription = probe.node.create_subscription(
            DiagnosticArray, topic, self._on, qos_profile(DIAGNOSTICS_QOS)
        )

    def _on(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == self.name:
                self.values = {kv.key: kv.value for kv in status.values}
                self.count += 1
                self.stamp_ns = time_to_ns(msg.header.stamp)

    def get(self, key: str, default: str = "") -> str:
        return self.values.get(key, default)
