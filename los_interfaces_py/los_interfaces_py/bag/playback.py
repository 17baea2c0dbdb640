"""Playback timing and topic selection for the player. Pure: no rclpy, no clock reads (the
wall time enters as an argument)."""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass


class PlaybackError(ValueError):
    """Invalid playback settings (remap rule, regex, rate)."""


@dataclass(frozen=True)
class PlaybackClock:
    """Bag time <-> wall time for one pass: bag time ``bag_start_ns`` plays at ``wall_start``
    [s, monotonic] and time runs ``rate`` times faster than the wall."""

    bag_start_ns: int
    wall_start: float
    rate: float

    def __post_init__(self) -> None:
        if not self.rate > 0:
            raise PlaybackError(f"rate must be > 0, got {self.rate}")

    def wall_time(self, bag_ns: int) -> float:
        """When (wall, monotonic seconds) a message stamped ``bag_ns`` is due."""
        return self.wall_start + (bag_ns - self.bag_start_ns) / 1e9 / self.rate

    def bag_time(self, wall: float, not_after_ns: int | None = None) -> int:
        """The bag time [ns] at wall time ``wall``, capped at ``not_after_ns`` (the next message),
        so that a /clock published between messages never runs ahead of the data."""
        ns = self.bag_start_ns + int(round((wall - self.wall_start) * self.rate * 1e9))
        ns = max(ns, self.bag_start_ns)
        return min(ns, not_after_ns) if not_after_ns is not None else ns


def parse_remaps(rules: Iterable[str]) -> dict[str, str]:
    """``["/a:=/b", ...]`` -> {"/a": "/b"}. Raises PlaybackError on a malformed rule."""
    remaps: dict[str, str] = {}
    for rule in rules:
        source, sep, target = rule.partition(":=")
        if not sep or not source.strip() or not target.strip():
            raise PlaybackError(f"remap {rule!r}: must be from:=to")
        remaps[_absolute(source.strip())] = _absolute(target.strip())
    return remaps


def _absolute(topic: str) -> str:
    return topic if topic.startswith("/") else "/" + topic


def select_topics(
    available: Sequence[str],
    topics: Sequence[str] = (),
    exclude_regex: str = "",
    clock_from_bag_time: bool = False,
) -> list[str]:
    """The bag topics to replay: ``topics`` (all when empty), less those matching
    ``exclude_regex``; the recorded /clock is left out when the player publishes its own."""
    try:
        exclude = re.compile(exclude_regex) if exclude_regex else None
    except re.error as error:
        raise PlaybackError(f"exclude regex {exclude_regex!r}: {error}") from None
    wanted = {_absolute(t) for t in topics}
    unknown = sorted(wanted - set(available))
    if unknown:
        raise PlaybackError(
            f"topics not in the bag: {', '.join(unknown)} (the bag has: {', '.join(available)})"
        )
    chosen = []
    for topic in available:
        if wanted and topic not in wanted:
            continue
        if exclude and exclude.search(topic):
            continue
        if clock_from_bag_time and topic == "/clock" and "/clock" not in wanted:
            continue
        chosen.append(topic)
    return chosen


def output_topic(topic: str, remaps: Mapping[str, str]) -> str:
    return remaps.get(topic, topic)
