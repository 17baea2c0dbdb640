"""Publisher allow-lists, the pure part (no rclpy; docs/design.md, "Trust"): which nodes may
publish on one of a node's inputs, and what to do with a message from a given publisher.

A message arrives with its publisher's GID (the DDS writer GUID, 16 bytes); the ROS graph maps
endpoint GIDs to node names. ``PublisherGate`` keeps that map for one subscription
(``learn``, from ``Node.get_publishers_info_by_topic``) and decides per GID:

- ``ACCEPT``: the GID belongs to an allowed node;
- ``FOREIGN``: it belongs to another node; such messages are dropped and counted per foreign
  publisher (``foreign``);
- ``UNKNOWN``: the graph cannot name it (yet: it learns a node's name a moment after DDS has
  matched the endpoint, longer on a loaded machine): the caller holds the message and asks
  again after the next ``learn``. There is no timeout: a wall-clock one turns a slow
  discovery into lost data (seen: a loaded launcher's graph named its peers only after more
  than 2 s, and the lockstep clock waited for ever for the messages dropped). A DDS
  participant that is no ROS node stays UNKNOWN; ``unknown_for`` says for how long.

A GID's verdict never changes once it is ACCEPT or FOREIGN (a GID names one endpoint of one
process for its whole life). Names are fully qualified (``/g1/sensor_1``); ``qualified_names``
turns a parameter's list, relative names resolved in the subscriber's namespace, into them.
"""

from __future__ import annotations

import re
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from enum import Enum

ANY = "*"  # the one allow-list entry that accepts every publisher
#: The node name the ROS graph gives an endpoint whose participant has not said its nodes yet.
UNKNOWN_NODE_NAMES = ("_NODE_NAME_UNKNOWN_",)
_SEGMENT = r"[A-Za-z_][A-Za-z0-9_]*"
_NODE_NAME = re.compile(rf"/?(?:{_SEGMENT}/)*{_SEGMENT}")


class AllowListError(ValueError):
    """An allow-list entry that is not a node name (the message names the entry)."""


class Verdict(Enum):
    ACCEPT = "accept"
    FOREIGN = "foreign"
    UNKNOWN = "unknown"


def qualified_names(entries: Sequence[str], namespace: str) -> frozenset[str] | None:
    """The fully qualified node names of an allow-list parameter; None: any publisher (the
    single entry ``*``). Relative names are resolved in ``namespace`` (the subscriber's)."""
    if not entries:
        raise AllowListError(f"empty: no node could publish; {ANY!r} accepts any publisher")
    if ANY in entries:
        if len(entries) > 1:
            raise AllowListError(f"{ANY!r} accepts any publisher and stands alone, got {entries}")
        return None
    names = set()
    for entry in entries:
        if not isinstance(entry, str) or not _NODE_NAME.fullmatch(entry):
            raise AllowListError(
                f"{entry!r} is not a node name (name or /namespace/name: letters, digits, _)"
            )
        names.add(entry if entry.startswith("/") else qualify(namespace, entry))
    return frozenset(names)


def qualify(namespace: str, name: str) -> str:
    """``namespace`` + ``name`` as a fully qualified node name (``/`` + ``sensor_1``)."""
    return f"{namespace.rstrip('/')}/{name}"


def gid_text(gid: bytes) -> str:
    """A GID as ROS tools print it (hex bytes separated by dots)."""
    return ".".join(f"{b:02x}" for b in gid)


@dataclass
class PublisherGate:
    """One subscription's allow-list and its publishers' verdicts (module docstring)."""

    topic: str  # fully resolved, for messages
    allowed: frozenset[str] | None  # fully qualified node names; None: any
    names: dict[bytes, str] = field(default_factory=dict)  # GID -> node, from the graph
    verdicts: dict[bytes, Verdict] = field(default_factory=dict)
    first_seen: dict[bytes, float] = field(default_factory=dict)  # unknown GID -> first asked
    foreign: Counter = field(default_factory=Counter)  # foreign publisher -> messages dropped

    def learn(self, endpoints: Iterable[tuple[bytes, str]]) -> None:
        """Take the graph's publishers of the topic: (endpoint GID, fully qualified node)."""
        for gid, node in endpoints:
            if node.rsplit("/", 1)[-1] not in UNKNOWN_NODE_NAMES:
                self.names.setdefault(bytes(gid), node)  # a GID is one endpoint for life

    def verdict(self, gid: bytes, now_s: float) -> Verdict:
        """ACCEPT, FOREIGN or UNKNOWN for a message from ``gid`` (steady time ``now_s``)."""
        if self.allowed is None:
            return Verdict.ACCEPT  # anyone: no need to know who
        known = self.verdicts.get(gid)
        if known is not None:
            return known
        node = self.names.get(gid)
        if node is None:
            self.first_seen.setdefault(gid, now_s)
            return Verdict.UNKNOWN
        verdict = Verdict.ACCEPT if node in self.allowed else Verdict.FOREIGN
        self.verdicts[gid] = verdict
        self.first_seen.pop(gid, None)
        return verdict

    def unknown_for(self, gid: bytes, now_s: float) -> float:
        """How long [s] ``gid`` has been unknown to the graph (0: it is not unknown)."""
        first = self.first_seen.get(gid)
        return 0.0 if first is None else now_s - first

    def publisher(self, gid: bytes) -> str:
        """The node behind ``gid``, or a description of an unresolved one."""
        return self.names.get(gid) or f"unresolved publisher {gid_text(gid)}"

    def drop(self, gid: bytes) -> bool:
        """Count a dropped message of ``gid``; True the first time this publisher is dropped
        (name it once in the log)."""
        who = self.publisher(gid)
        self.foreign[who] += 1
        return self.foreign[who] == 1

    def summary(self) -> str:
        """The foreign publishers and their dropped counts, e.g. ``/intruder (185)``."""
        return ", ".join(f"{who} ({n})" for who, n in sorted(self.foreign.items()))

    def describe_allowed(self) -> str:
        return ANY if self.allowed is None else ", ".join(sorted(self.allowed))
