"""A node's publisher allow-lists (docs/design.md, "Trust"): every data input takes a message
only from the nodes allowed to publish it; the rest are dropped, counted per foreign
publisher, named once in the log and in the node's diagnostics.

Parameters, one list per input (read-only, like every parameter here):

- ``<input>.allowed_publishers`` (string array): the nodes that may publish on that input,
  names relative to the node's namespace or absolute; ``['*']`` accepts any publisher. The
  defaults are the topic table's publishers (``topics.allowed_publisher``);
- ``extra_allowed_publishers`` (string array, default empty): nodes allowed on every input,
  e.g. ``['player']`` to replay a bag into this node (README, "Replay a run into a changed
  observer").

An entry that is not a node name, or an empty list, is an invalid parameter (exit status 2,
one line). The node's inputs are made through ``LockstepParticipant.subscription(...,
gate=allowed.gate(key))``; the node must be spun by ``publisher_gid.GidExecutor`` (``run_node``
does), which gives each message its publisher's GID. A message whose GID the graph cannot name
yet is held (not taken: in lockstep it holds the clock) and looked up again every 20 ms
(every 0.5 s after UNRESOLVED_WARN, when it is named in the log once); messages of known
publishers do not wait. There is no timeout (``allow_list``) while the publisher is in the
graph: at most MAX_HELD messages are held per publisher, the oldest are dropped and counted as
foreign; a publisher gone from the graph unnamed (UNRESOLVED_WARN after its first message) has
its held messages dropped and counted as foreign.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from los_interfaces_py.allow_list import (
    AllowListError,
    PublisherGate,
    Verdict,
    gid_text,
    qualified_names,
    qualify,
)
from los_interfaces_py.publisher_gid import PUBLISHER_GID, mark
from los_interfaces_py.ros_params import Param, declare_parameters

EXTRA_PARAMETER = "extra_allowed_publishers"
RESOLVE_PERIOD = 0.02  # [s, steady] how often held messages' publishers are looked up again
UNRESOLVED_WARN = 2.0  # [s, steady] a publisher still unnamed is logged, then looked up slower
SLOW_RESOLVE_PERIOD = 0.5  # [s, steady] ... every this often
MAX_HELD = 1000  # messages held per unresolved publisher; the oldest are dropped as foreign


def _entries_problem(value: list[str]) -> str | None:
    try:
        qualified_names(value, "/")
    except AllowListError as error:
        return str(error)
    return None


def allowed_parameter(key: str, default: Sequence[str]) -> Param:
    return Param(
        f"{key}.allowed_publishers",
        list(default),
        f"the nodes that may publish on the {key} input (relative to this node's namespace, "
        "or absolute); ['*']: any publisher",
        check=_entries_problem,
    )


EXTRA = Param(
    EXTRA_PARAMETER,
    [],
    "nodes also allowed to publish on every input of this node (e.g. ['player'] to replay a "
    "bag into it)",
    check=lambda v: None if not v else _entries_problem(v),
)


class InputGate:
    """One subscription's gate: the two-argument callback that admits, holds or drops."""

    def __init__(self, owner: AllowedPublishers, key: str, allowed: frozenset[str] | None):
        self.owner, self.key = owner, key
        self.gate = PublisherGate("", allowed)
        self.subscription: Any = None
        self.held: dict[bytes, deque] = {}
        self.warned: set[bytes] = set()  # unresolved publishers named in the log
        self._last_refresh = 0.0
        self._deliver: Callable[[Any], None] = lambda msg: None

    def callback(self, deliver: Callable[[Any], None]) -> Callable[[Any, Any], None]:
        """The subscription callback for the message handler ``deliver``."""
        self._deliver = deliver
        return self.on_message

    def attach(self, subscription: Any) -> None:
        """Bind the gate to its subscription (taken with the publisher GID from now on)."""
        self.subscription = mark(subscription)
        self.gate.topic = subscription.topic_name

    def on_message(self, msg: Any, info: Mapping[str, Any]) -> None:
        gid = info.get(PUBLISHER_GID) if isinstance(info, Mapping) else None
        if gid is None:  # not spun by a GidExecutor: nothing to check the publisher by
            self.owner.unverifiable(self)
            return
        held = self.held.get(gid)
        if held is not None:  # behind earlier messages of the same publisher
            self._hold(gid, held, msg)
            return
        verdict = self.gate.verdict(gid, time.monotonic())
        if verdict is Verdict.UNKNOWN:
            self.refresh()
            verdict = self.gate.verdict(gid, time.monotonic())
        if verdict is Verdict.ACCEPT:
            self._deliver(msg)
        elif verdict is Verdict.FOREIGN:
            self._drop(gid)
        else:
            self.held[gid] = deque()
            self._hold(gid, self.held[gid], msg)
            self.owner.resolve_later()

    def _hold(self, gid: bytes, held: deque, msg: Any) -> None:
        if len(held) >= MAX_HELD:
            held.popleft()
            self._drop(gid)
        held.append(msg)

    def _drop(self, gid: bytes) -> None:
        if self.gate.drop(gid):
            self.owner.node.get_logger().warning(
                f"{self.gate.topic}: dropping messages from {self.gate.publisher(gid)}: not an "
                f"allowed publisher (allowed: {self.gate.describe_allowed()}; "
                f"{self.key}.allowed_publishers); counted in diagnostics foreign_publishers"
            )

    def refresh(self) -> list[tuple[bytes, str]]:
        """Learn the topic's publishers from the graph; returns them (GID, node)."""
        self._last_refresh = time.monotonic()
        endpoints = [
            (bytes(e.endpoint_gid), qualify(e.node_namespace, e.node_name))
            for e in self.owner.node.get_publishers_info_by_topic(self.gate.topic)
        ]
        self.gate.learn(endpoints)
        return endpoints

    def resolve_held(self) -> bool:
        """Deliver or drop the held messages whose publisher is now known; True while some
        are still held."""
        if not self.held:
            return False
        now = time.monotonic()
        waited = min(self.gate.unknown_for(gid, now) for gid in self.held)
        if waited > UNRESOLVED_WARN and now - self._last_refresh < SLOW_RESOLVE_PERIOD:
            return True
        endpoints = self.refresh()
        present = {g for g, _ in endpoints}
        for gid in list(self.held):
            verdict = self.gate.verdict(gid, now)
            if verdict is Verdict.UNKNOWN and self._gone(gid, now, present):
                verdict = Verdict.FOREIGN  # left the graph unnamed: nothing to check it by
            if verdict is Verdict.UNKNOWN:
                self._warn_unresolved(gid, now, endpoints)
                continue
            for msg in self.held.pop(gid):
                if verdict is Verdict.ACCEPT:
                    self._deliver(msg)
                else:
                    self._drop(gid)
        return bool(self.held)

    def _gone(self, gid: bytes, now: float, present: set[bytes]) -> bool:
        """An unnamed publisher no longer (or never) in the graph's list of the topic's
        publishers, UNRESOLVED_WARN after its first message: it left (a process that sent and
        exited, or was killed) before the graph named it."""
        return gid not in present and self.gate.unknown_for(gid, now) >= UNRESOLVED_WARN

    def _warn_unresolved(self, gid: bytes, now: float, endpoints: list) -> None:
        if gid in self.warned or self.gate.unknown_for(gid, now) < UNRESOLVED_WARN:
            return
        self.warned.add(gid)
        shown = ", ".join(f"{node} {gid_text(g)}" for g, node in endpoints) or "none"
        self.owner.node.get_logger().warning(
            f"{self.gate.topic}: holding {len(self.held[gid])} message(s) from "
            f"{self.gate.publisher(gid)}, which the ROS graph has not named for "
            f"{self.gate.unknown_for(gid, now):.1f} s (a DDS participant that is no ROS node, "
            f"or a slow discovery); the graph's publishers of the topic: {shown}"
        )

    def held_count(self) -> int:
        return sum(len(q) for q in self.held.values())


class AllowedPublishers:
    """A node's allow-lists (module docstring): ``AllowedPublishers(node, {input key: default
    publishers})`` declares and validates the parameters; ``gate(key)`` makes an input's gate."""

    def __init__(self, node: Node, inputs: Mapping[str, Sequence[str]]) -> None:
        self.node = node
        values = declare_parameters(
            node, [*(allowed_parameter(k, d) for k, d in inputs.items()), EXTRA]
        )
        namespace = node.get_namespace()
        extra_entries = values[EXTRA_PARAMETER]
        extra = qualified_names(extra_entries, namespace) if extra_entries else frozenset()
        #: input key -> the fully qualified nodes allowed on it; None: any publisher
        self.allowed: dict[str, frozenset[str] | None] = {}
        for key in inputs:
            names = qualified_names(values[f"{key}.allowed_publishers"], namespace)
            self.allowed[key] = None if names is None or extra is None else names | extra
        self.gates: list[InputGate] = []
        self.unverified = 0
        self._timer: Any = None

    def gate(self, key: str) -> InputGate:
        gate = InputGate(self, key, self.allowed[key])
        self.gates.append(gate)
        return gate

    def resolve_later(self) -> None:
        if self._timer is None:
            self._timer = self.node.create_timer(
                RESOLVE_PERIOD, self._resolve, clock=Clock(clock_type=ClockType.STEADY_TIME)
            )

    def _resolve(self) -> None:
        still = [gate.resolve_held() for gate in self.gates]
        if not any(still) and self._timer is not None:
            self._timer.cancel()
            self.node.destroy_timer(self._timer)
            self._timer = None

    def unverifiable(self, gate: InputGate) -> None:
        self.unverified += 1
        if self.unverified == 1:
            self.node.get_logger().error(
                f"{gate.gate.topic}: messages come without their publisher's GID (the node is "
                "not spun by publisher_gid.GidExecutor): dropped, allow-lists cannot be checked"
            )

    def values(self) -> dict[str, Any]:
        """Diagnostics: ``foreign_messages`` (dropped in all) and ``foreign_publishers``
        (``<topic>: <node> (<count>), ...; ...``, empty: none)."""
        parts = [f"{g.gate.topic}: {g.gate.summary()}" for g in self.gates if g.gate.foreign]
        total = sum(sum(g.gate.foreign.values()) for g in self.gates) + self.unverified
        return {
            "foreign_messages": total,
            "foreign_publishers": "; ".join(parts),
            "held_unresolved": sum(g.held_count() for g in self.gates),
        }


class PublisherCensus:
    """For a node that takes every message (the recorder): who published what on a topic
    that the topic table gives a publisher node. Messages are handed on at once, whoever sent
    them; a publisher other than the table's is counted (``foreign``) and named once in the
    log. A GID the graph cannot name yet is counted when it can (``summary`` counts the ones
    never named as unresolved publishers)."""

    def __init__(self, node: Node, topic: str, expected: str) -> None:
        self.node = node
        self.gate = PublisherGate(topic, frozenset({expected}))
        self.unresolved: dict[bytes, int] = {}  # GID -> messages not yet classified
        self._last_refresh = -1.0

    def callback(self, deliver: Callable[[Any], None]) -> Callable[[Any, Any], None]:
        def on_message(msg: Any, info: Mapping[str, Any]) -> None:
            deliver(msg)
            gid = info.get(PUBLISHER_GID) if isinstance(info, Mapping) else None
            if gid is not None:
                self.unresolved[gid] = self.unresolved.get(gid, 0) + 1
                self.classify(refresh=self.gate.verdicts.get(gid) is None)

        return on_message

    def classify(self, refresh: bool = True) -> None:
        """Count the messages of every publisher the graph can now name."""
        now = time.monotonic()
        if refresh and now - self._last_refresh >= RESOLVE_PERIOD:
            self._last_refresh = now
            endpoints = self.node.get_publishers_info_by_topic(self.gate.topic)
            self.gate.learn(
                (bytes(e.endpoint_gid), qualify(e.node_namespace, e.node_name)) for e in endpoints
            )
        now = time.monotonic()
        for gid in list(self.unresolved):
            verdict = self.gate.verdict(gid, now)
            if verdict is Verdict.UNKNOWN:
                continue
            count = self.unresolved.pop(gid)
            if verdict is Verdict.FOREIGN:
                first = self.gate.drop(gid)
                self.gate.foreign[self.gate.publisher(gid)] += count - 1
                if first:
                    self.node.get_logger().warning(
                        f"{self.gate.topic}: recording messages from {self.gate.publisher(gid)}"
                        f", not its publisher {self.gate.describe_allowed()} by the topic table"
                    )

    def summary(self) -> str:
        """The foreign publishers and those the graph never named, with their counts."""
        self.classify()
        unnamed = [f"{self.gate.publisher(g)} ({n})" for g, n in sorted(self.unresolved.items())]
        return ", ".join([p for p in [self.gate.summary()] if p] + unnamed)
