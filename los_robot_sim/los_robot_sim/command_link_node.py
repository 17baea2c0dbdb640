"""command_link: the latency injector on a DDS path (by default observer/cmd -> robot/cmd).

Every message on ``input_topic`` is taken as serialized bytes (``raw=True``), held for
``delay + delay_steps * sample_time`` (+ uniform jitter, clipped at >= 0) of ROS time or
dropped with ``drop_probability``, and republished byte for byte on ``output_topic``. It never
deserializes, so it works for any message type (``message_type``; "" detects the type of the
input topic from the graph, waiting until a publisher appears). The logic is
``los_robot_sim.core.link.DelayLine``; this node only moves bytes and reads the clock. The
input is taken only from ``cmd.allowed_publishers`` (default: observer; README, "Trust").
"""

from __future__ import annotations

import math
import sys
from typing import Any

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from los_interfaces_py.allowed_publishers import AllowedPublishers
from los_interfaces_py.lockstep_participant import LOCKSTEP_PARAMETER, LockstepParticipant
from los_interfaces_py.params import LINK_NODE
from los_interfaces_py.ros_params import (
    Param,
    ParameterError,
    declare_parameters,
    diagnostics_message,
    import_message_type,
    on_backward_time_jump,
    positive_problem,
    qos_profile,
    report_matching_while_held,
    run_node,
)
from los_interfaces_py.timebase import sample_time_problem
from los_interfaces_py.topics import (
    COMMAND,
    DATA_QOS,
    DIAGNOSTICS,
    DIAGNOSTICS_QOS,
    ROBOT_COMMAND,
    allowed_publisher,
)
from los_robot_sim.core.link import DelayLine

TYPE_DETECTION_PERIOD = 0.1  # [s, steady clock] how often the graph is polled for the input type


def _message_type_problem(value: str) -> str | None:
    if value == "":
        return None
    try:
        import_message_type(value)
    except ValueError as error:
        return str(error)
    return None


def _topic_problem(value: str) -> str | None:
    return None if value.strip() else "must be a topic name, got an empty string"


PARAMETERS = (
    Param("input_topic", COMMAND.name, "topic whose messages are delayed", check=_topic_problem),
    Param(
        "output_topic",
        ROBOT_COMMAND.name,
        "topic the delayed messages are republished on",
        check=_topic_problem,
    ),
    Param(
        "message_type",
        COMMAND.type_name,
        "message type of both topics, pkg/msg/Type; empty: detect it from the graph (waits for "
        "the input topic)",
        check=_message_type_problem,
    ),
    Param("delay", 0.0, "fixed delay [s of ROS time]", min=0.0),
    Param(
        "delay_steps",
        0,
        "further delay in samples: total delay = delay + delay_steps * sample_time",
        min=0,
    ),
    Param(
        "sample_time",
        0.1,
        "sample time T_s [s] for delay_steps",
        min=0.0,
        check=sample_time_problem,
    ),
    Param(
        "jitter",
        0.0,
        "uniform jitter [s]: each delay + U[-jitter, +jitter], clipped at >= 0",
        min=0.0,
    ),
    Param("drop_probability", 0.0, "probability that a message is dropped", min=0.0, max=1.0),
    Param("seed", 0, "seed of the drop and jitter draws (numpy default_rng)", min=0),
    Param(
        "check_period",
        0.002,
        "how often due messages are released [s of ROS time]",
        min=0.0,
        check=positive_problem,
    ),
    Param("max_pending", 10000, "most messages held at once; more are refused and counted", min=1),
    Param(
        "diagnostics_period",
        1.0,
        "period of the /diagnostics status [s of ROS time]",
        min=0.0,
        check=positive_problem,
    ),
    LOCKSTEP_PARAMETER,
)


def _ms(ns: float | None) -> str:
    return "nan" if ns is None or (isinstance(ns, float) and math.isnan(ns)) else f"{ns / 1e6:.3f}"


class CommandLinkNode(Node):
    """Delays (and optionally drops) the serialized messages of one topic onto another."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(LINK_NODE, **kwargs)
        p = declare_parameters(self, PARAMETERS)
        try:
            self._input = self.resolve_topic_name(p["input_topic"])
        except RuntimeError as error:
            raise ParameterError(f"input_topic: {str(error).split(', at ')[0]}") from None
        try:
            self._output = self.resolve_topic_name(p["output_topic"])
        except RuntimeError as error:
            raise ParameterError(f"output_topic: {str(error).split(', at ')[0]}") from None
        if self._input == self._output:
            raise ParameterError(
                f"output_topic: must differ from input_topic, both resolve to {self._input}"
            )
        self._delay_s = p["delay"] + p["delay_steps"] * p["sample_time"]
        self._line = DelayLine(
            self._delay_s, p["jitter"], p["drop_probability"], p["seed"], p["max_pending"]
        )
        self._params = p
        self._type_name: str | None = None
        self._pub = None
        self._sub = None
        self._check_timer = None
        self._detect_timer = None
        self._summary_logged = False
        self._time_resets = 0

        # Lockstep: held messages are released from the tick of their release time, which is
        # the link's next deadline (a dropped one is taken and never sent: nothing awaits it).
        self.lockstep = LockstepParticipant(
            self, p["lockstep"], on_tick=self._release, next_deadline=self._line.next_release_ns
        )
        # cmd.allowed_publishers: the input only from the observer by default.
        self._allowed = AllowedPublishers(self, {"cmd": [allowed_publisher(COMMAND)]})
        self._diag_pub = self.create_publisher(
            DiagnosticArray, DIAGNOSTICS.name, qos_profile(DIAGNOSTICS_QOS)
        )
        self._diag_timer = self.create_timer(p["diagnostics_period"], self._publish_diagnostics)
        self._jump_handle = on_backward_time_jump(self, self._on_time_jump)
        report_matching_while_held(self, self._diag_pub)
        if p["message_type"]:
            self._connect(p["message_type"], import_message_type(p["message_type"]))
        else:
            self.get_logger().info(
                f"waiting for a publisher on {self._input} to learn its message type"
            )
            self._detect_timer = self.create_timer(
                TYPE_DETECTION_PERIOD,
                self._detect_type,
                clock=Clock(clock_type=ClockType.STEADY_TIME),
            )

    # ------------------------------------------------------------------ setup
    def _connect(self, type_name: str, msg_type: Any) -> None:
        qos = qos_profile(DATA_QOS)
        self._type_name = type_name
        self._pub = self.lockstep.publisher(msg_type, self._output, qos)
        self._sub = self.lockstep.subscription(
            msg_type, self._input, self._on_message, qos, raw=True, gate=self._allowed.gate("cmd")
        )
        if not self.lockstep.enabled:
            self._check_timer = self.create_timer(self._params["check_period"], self._on_check)
        self.get_logger().info(
            f"{self._input} -> {self._output} ({type_name}): delay {self._delay_s:.6g} s, jitter "
            f"{self._params['jitter']:.6g} s, drop probability "
            f"{self._params['drop_probability']:.6g}, seed {self._params['seed']}"
        )

    def _detect_type(self) -> None:
        types = dict(self.get_topic_names_and_types()).get(self._input)
        if not types:
            return
        if len(types) > 1:
            self.get_logger().warning(
                f"{self._input} carries several types {types}; using {types[0]}"
            )
        try:
            msg_type = import_message_type(types[0])
        except ValueError as error:
            self.get_logger().error(f"{self._input}: {error}", throttle_duration_sec=10.0)
            return
        self.destroy_timer(self._detect_timer)
        self._detect_timer = None
        self._connect(types[0], msg_type)

    # ------------------------------------------------------------------ data path
    def _on_message(self, data: bytes) -> None:
        now = self.lockstep.now_ns()
        if self._line.push(data, now) is None:
            self.get_logger().debug(
                f"dropped message {self._line.received} ({self._line.dropped} dropped, "
                f"{self._line.overflowed} refused: queue full)"
            )
            if self._line.overflowed:
                self.get_logger().warning(
                    f"{self._line.overflowed} messages refused: {self._line.pending} pending",
                    throttle_duration_sec=5.0,
                )
        self._release(now)  # a zero delay goes straight through

    def _on_time_jump(self, delta_ns: int) -> None:
        """ROS time went back (a sim clock restarted, a bag looping): the waiting messages'
        release times belong to the old timeline, so they are dropped and the draws start again."""
        if not self._line.received:
            return
        self._time_resets += 1
        dropped = self._line.flush(self._params["seed"])
        self.get_logger().warning(
            f"ROS time jumped back by {-delta_ns / 1e9:.3f} s: link reset, {dropped} waiting "
            "messages dropped"
        )

    def _on_check(self) -> None:
        self._release(self.get_clock().now().nanoseconds)

    def _release(self, now_ns: int) -> None:
        for item in self._line.pop_due(now_ns):
            self._pub.publish(item.payload)

    # ------------------------------------------------------------------ reporting
    def _values(self) -> dict[str, str]:
        stats = self._line.stats()
        return {
            "input_topic": self._input,
            "output_topic": self._output,
            "message_type": self._type_name or "(waiting for the input topic)",
            "configured_delay_ms": f"{self._delay_s * 1e3:.3f}",
            "jitter_ms": f"{self._params['jitter'] * 1e3:.3f}",
            "drop_probability": f"{self._params['drop_probability']:.6g}",
            "received": str(self._line.received),
            "released": str(self._line.released),
            "dropped": str(self._line.dropped),
            "overflowed": str(self._line.overflowed),
            "pending": str(self._line.pending),
            "flushed": str(self._line.flushed),
            "time_resets": str(self._time_resets),
            "applied_delay_count": str(stats.count),
            "applied_delay_mean_ms": _ms(stats.mean_ns),
            "applied_delay_min_ms": _ms(stats.min_ns),
            "applied_delay_max_ms": _ms(stats.max_ns),
            "applied_delay_last_ms": _ms(stats.last_ns),
            "max_release_lateness_ms": _ms(self._line.max_release_lateness_ns),
            **{k: str(v) for k, v in self._allowed.values().items()},
        }

    def _publish_diagnostics(self) -> None:
        if self._type_name is None:
            level, message = DiagnosticStatus.WARN, "waiting for the input topic's type"
        elif self._line.overflowed:
            level, message = DiagnosticStatus.WARN, "queue full: messages refused"
        else:
            level, message = DiagnosticStatus.OK, "delaying"
        self._diag_pub.publish(
            diagnostics_message(
                self.get_name(),
                level,
                message,
                self._values(),
                self.get_clock().now().nanoseconds,
                self.get_fully_qualified_name(),
            )
        )

    def summary(self) -> str:
        """One line: what the link did (also logged at shutdown)."""
        v = self._values()
        return (
            f"link {v['input_topic']} -> {v['output_topic']}: received {v['received']}, released "
            f"{v['released']}, dropped {v['dropped']}, refused {v['overflowed']}, pending "
            f"{v['pending']}; applied delay [ms] mean {v['applied_delay_mean_ms']} min "
            f"{v['applied_delay_min_ms']} max {v['applied_delay_max_ms']} (configured "
            f"{v['configured_delay_ms']}, jitter {v['jitter_ms']})"
        )

    def destroy_node(self) -> None:
        summary, first = self.summary(), not self._summary_logged
        self._summary_logged = True
        if first and self.context.ok():
            self.get_logger().info(summary)
        super().destroy_node()
        if first and not self.context.ok():
            # After Ctrl-C the context is gone: log once the node (and its /rosout publisher) is
            # destroyed, so that the line reaches the console without a rosout error.
            self.get_logger().info(summary)


def main(args: list[str] | None = None) -> int:
    return run_node(CommandLinkNode, args)


if __name__ == "__main__":
    sys.exit(main())
