"""The lockstep barrier's pure core: when may simulated time advance? (No rclpy: the clock node
and every participating node wrap it; docs/design.md, "Lockstep", states the protocol.)

Each participating node reports, after it has finished everything it took or that fell due
through the simulated time ``done_ns``, one ``StepReport``: that time, the next simulated time
at which it has work of its own (a timer, a held command; None: only when a message comes),
and its cumulative counts of messages sent and taken per topic. Reports go on one topic as
``diagnostic_msgs/DiagnosticStatus`` key/values (``to_values`` / ``from_values``).

The clock advances from t when, in the latest report of every participant,
``done_ns >= t`` and the counts balance: for every topic and every node that takes it, the
messages it took equal the messages all its publishers sent (the counting test for
quiescence: a report is sent only after the processing it counts, so a message in flight
always shows as sent and not taken; a node that took more than its publishers' reports say
waits for those reports). It then advances to the earliest ``next_ns`` after t
(or by ``step_ns``, whichever comes first), so no node's deadline is jumped over.

A restarted node reports with a new ``incarnation``: its counts start again at 0. What its
earlier incarnation sent stays counted as sent (``retired``); what was sent to it before the
new one first reported is not awaited (``baseline``). A node that stops reporting holds the
clock; ``Barrier.holders`` names each node that holds it and why, and ``since`` when. A node
that leaves on purpose (stopped by its launcher) is reported ``left``: its counts are retired
and it is no longer awaited. ``DepartureWatch`` tells how long a node that holds the clock has
been gone from the graph (the clock ends the run after a stated timeout).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

#: The DiagnosticStatus key of each field; the counts are "sent:<topic>" and "taken:<topic>".
DONE_KEY, NEXT_KEY, INCARNATION_KEY = "done_ns", "next_ns", "incarnation"
NOT_STARTED = -1  # done_ns of a node that has not had a tick yet
LEFT_KEY = "left"  # present (value "true") only in the report of a node that left on purpose
SENT_PREFIX, TAKEN_PREFIX = "sent:", "taken:"


class LockstepError(ValueError):
    """A lockstep report that cannot be read; the message names the node and the key."""


@dataclass(frozen=True)
class StepReport:
    node: str  # fully qualified node name
    incarnation: str  # changes when the node's process restarts
    done_ns: int  # every message taken and every deadline up to this sim time is processed
    # (NOT_STARTED: no step done yet, the node announces itself)
    next_ns: int | None  # its own next deadline (sim time), None: only messages wake it
    sent: Mapping[str, int] = field(default_factory=dict)  # topic -> cumulative count
    taken: Mapping[str, int] = field(default_factory=dict)  # topic -> cumulative count
    left: bool = False  # the node left the graph on purpose: no longer awaited


def left_report(node: str) -> StepReport:
    """The report a launcher sends for a node it stopped on purpose."""
    return StepReport(node, "", 0, None, left=True)


def to_values(report: StepReport) -> list[tuple[str, str]]:
    """The report as DiagnosticStatus key/values (the status name carries ``report.node``)."""
    values = [
        (INCARNATION_KEY, report.incarnation),
        (DONE_KEY, str(report.done_ns)),
        (NEXT_KEY, "" if report.next_ns is None else str(report.next_ns)),
    ]
    values += [(SENT_PREFIX + t, str(n)) for t, n in sorted(report.sent.items())]
    values += [(TAKEN_PREFIX + t, str(n)) for t, n in sorted(report.taken.items())]
    if report.left:
        values.append((LEFT_KEY, "true"))
    return values


def _count(node: str, key: str, text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise LockstepError(
            f"lockstep report of {node}: {key}: not an integer: {text!r}"
        ) from None
    if value < 0:
        raise LockstepError(f"lockstep report of {node}: {key}: must be >= 0, got {value}")
    return value


def from_values(node: str, values: Iterable[tuple[str, str]]) -> StepReport:
    """The report of ``node`` from its key/values; LockstepError on a missing or bad key."""
    pairs = dict(values)
    if pairs.get(LEFT_KEY) == "true":
        return left_report(node)
    for key in (INCARNATION_KEY, DONE_KEY, NEXT_KEY):
        if key not in pairs:
            raise LockstepError(f"lockstep report of {node}: {key}: missing")
    next_text = pairs[NEXT_KEY]
    return StepReport(
        node=node,
        incarnation=pairs[INCARNATION_KEY],
        done_ns=NOT_STARTED
        if pairs[DONE_KEY] == str(NOT_STARTED)
        else _count(node, DONE_KEY, pairs[DONE_KEY]),
        next_ns=None if next_text == "" else _count(node, NEXT_KEY, next_text),
        sent={
            k[len(SENT_PREFIX) :]: _count(node, k, v)
            for k, v in pairs.items()
            if k.startswith(SENT_PREFIX)
        },
        taken={
            k[len(TAKEN_PREFIX) :]: _count(node, k, v)
            for k, v in pairs.items()
            if k.startswith(TAKEN_PREFIX)
        },
    )


@dataclass(frozen=True)
class Holder:
    """A node that keeps the clock at ``time_ns``, why, and since when (wall seconds)."""

    node: str
    reason: str
    since: float


class Barrier:
    """The clock's view of the participants: their latest reports, and whether time may advance.

    ``expected`` nodes are awaited from the start (the launcher's plan); any other node that
    reports joins (a node started by hand). Wall time enters as an argument (``now``).
    """

    def __init__(self, expected: Sequence[str] = (), step_ns: int = 0) -> None:
        self.expected = list(dict.fromkeys(expected))
        self.step_ns = int(step_ns)
        self.latest: dict[str, StepReport] = {}
        self.retired: dict[str, int] = {}  # topic -> sent by incarnations that are gone
        self.baseline: dict[tuple[str, str], int] = {}  # (node, topic) -> not awaited
        self.restarts: dict[str, int] = {}
        self.started = False
        self.departed: set[str] = set()  # nodes that left on purpose
        self._gone: set[tuple[str, str]] = set()  # (node, incarnation) of those that left
        self._holding_since: dict[tuple[str, str], float] = {}

    @property
    def participants(self) -> list[str]:
        return self.expected + [n for n in self.latest if n not in self.expected]

    def report(self, report: StepReport) -> None:
        """Take a node's report (a new incarnation retires the old one's counts; a ``left``
        report retires the node)."""
        old = self.latest.get(report.node)
        if report.left:
            if old is not None:
                self._gone.add((old.node, old.incarnation))
                self._retire(old)
            self.expected = [n for n in self.expected if n != report.node]
            self.departed.add(report.node)
            return
        if (report.node, report.incarnation) in self._gone:
            return  # a late report of an incarnation that left: it no longer takes part
        self.departed.discard(report.node)
        restarted = old is not None and old.incarnation != report.incarnation
        if old is not None and restarted:
            self._gone.add((old.node, old.incarnation))  # its late reports are ignored
            self._retire(old)
        if restarted or (old is None and self.started):
            for topic in report.taken:  # what was sent before it came is not awaited
                unseen = self.sent_total(topic) - report.taken[topic]
                self.baseline[(report.node, topic)] = max(unseen, 0)
        self.latest[report.node] = report

    def start(self) -> None:
        """The clock left its start time: a node that reports for the first time from now on
        joins a running graph."""
        self.started = True

    def _retire(self, old: StepReport) -> None:
        """Count what a gone incarnation sent, also what it sent after its last report (the
        messages its subscribers took beyond the counts it reported). What it reported sent
        and a subscriber has not taken by now is not awaited: a process killed while its
        messages were on their way loses them (seen: an observer SIGKILLed at 15 s whose last
        estimates never reached the launcher's monitor), and its successor reports seconds
        later, long after anything still on its way would have arrived."""
        del self.latest[old.node]
        self.restarts[old.node] = self.restarts.get(old.node, 0) + 1
        for topic, n in old.sent.items():
            self.retired[topic] = self.retired.get(topic, 0) + n
            takers = [r for r in self.latest.values() if topic in r.taken]
            unreported = max((-self.missing(r, topic) for r in takers), default=0)
            self.retired[topic] += max(unreported, 0)
            for r in takers:
                lost = self.missing(r, topic)
                if lost > 0:
                    key = (r.node, topic)
                    self.baseline[key] = self.baseline.get(key, 0) + lost

    def sent_total(self, topic: str) -> int:
        return self.retired.get(topic, 0) + sum(r.sent.get(topic, 0) for r in self.latest.values())

    def missing(self, report: StepReport, topic: str) -> int:
        """Messages on ``topic`` sent and not yet taken by ``report.node``."""
        taken = report.taken[topic] + self.baseline.get((report.node, topic), 0)
        return self.sent_total(topic) - taken

    def reasons(self, time_ns: int) -> list[tuple[str, str]]:
        """(node, reason) of every participant that keeps the clock at ``time_ns``."""
        out = []
        for node in self.participants:
            report = self.latest.get(node)
            if report is None:
                out.append((node, "has not reported"))
                continue
            if report.done_ns < time_ns:
                out.append((node, f"has not finished {time_ns / 1e9:.6f} s"))
            for topic in sorted(report.taken):
                missing = self.missing(report, topic)
                if missing > 0:
                    out.append((node, f"{missing} message(s) on {topic} not yet taken"))
                elif missing < 0:  # its publisher's report is still on its way
                    out.append(
                        (node, f"took {-missing} message(s) on {topic} not yet reported sent")
                    )
        return out

    def may_advance(self, time_ns: int) -> bool:
        return not self.reasons(time_ns)

    def next_time(self, time_ns: int) -> int:
        """Where to advance from ``time_ns``: the earliest deadline after it, at most one step."""
        deadlines = [
            r.next_ns
            for r in self.latest.values()
            if r.next_ns is not None and r.next_ns > time_ns
        ]
        if self.step_ns > 0:
            deadlines.append(time_ns + self.step_ns)
        if not deadlines:
            raise LockstepError("no participant has a deadline after the current time")
        return min(deadlines)

    def holders(self, time_ns: int, now: float) -> list[Holder]:
        """Who holds the clock at ``time_ns``, each with the wall time it began holding it."""
        current = {(node, reason) for node, reason in self.reasons(time_ns)}
        self._holding_since = {key: self._holding_since.get(key, now) for key in sorted(current)}
        return [
            Holder(node, reason, since) for (node, reason), since in self._holding_since.items()
        ]


class DepartureWatch:
    """How long each node that holds the clock has been gone from the graph (wall seconds,
    passed in): ``gone(holding, present, now)`` -> [(node, seconds gone)] of the holders not in
    ``present``, longest gone first. A node back in the graph starts afresh."""

    def __init__(self) -> None:
        self._absent_since: dict[str, float] = {}

    def gone(
        self, holding: Iterable[str], present: Iterable[str], now: float
    ) -> list[tuple[str, float]]:
        absent = set(holding) - set(present)
        self._absent_since = {n: self._absent_since.get(n, now) for n in sorted(absent)}
        return sorted(
            ((n, now - since) for n, since in self._absent_since.items()), key=lambda x: -x[1]
        )
