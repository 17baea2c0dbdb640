"""Resuming from a checkpoint (pure decisions; the file I/O is ``checkpoint.read`` /
``checkpoint.write``): the checkpoint a previous observer left is read at start, resumed from
at the first detection or refused with the reason, and written after every fused sample.
Every decision returns the line the node logs; ``ResumeState`` is what the diagnostics show.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from los_interfaces_py.timebase import NS_PER_S
from los_observer.observer.core import checkpoint as checkpoints
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer


@dataclass(frozen=True)
class ResumeState:
    """Whether this observer resumed from a checkpoint, for the diagnostics."""

    resumed: bool = False
    checkpoint_t: float = math.nan  # [s] the checkpoint's last sample
    age: float = math.nan  # [s] from it to the first detection
    refused: str = ""  # why a checkpoint found was not used

    def values(self) -> dict[str, Any]:
        return {
            "resumed_from_checkpoint": str(self.resumed).lower(),
            "checkpoint_t": self.checkpoint_t,
            "checkpoint_age": self.age,
            "checkpoint_refused": self.refused,
        }


@dataclass(frozen=True)
class ResumeOutcome:
    """The first detection's decision: resumed (then the sample grid continues from
    ``origin_ns`` with ``stamp_ns`` released) or refused; ``message`` is the log line (info when
    resumed, a warning when not)."""

    resumed: bool
    message: str
    origin_ns: int | None = None
    stamp_ns: int | None = None
    discard_observer: bool = False  # the restore failed half-way: the node needs new filters


class CheckpointResume:
    """The checkpoint of ``path`` (None: no checkpoint), resumed from when at most
    ``max_age_ns`` older than the first detection."""

    def __init__(self, path: Path | None, max_age_ns: int) -> None:
        self.path = path
        self.max_age_ns = int(max_age_ns)
        self.state = ResumeState()
        self.pending: checkpoints.Checkpoint | None = None  # read, not yet resumed or refused

    def read(self) -> str | None:
        """Read the checkpoint a previous observer left (resumed from at the first detection);
        why not, as a log line, when the file is there but not a checkpoint."""
        if self.path is None or not self.path.exists():
            return None
        try:
            self.pending = checkpoints.read(self.path)
        except checkpoints.CheckpointError as error:
            self.state = ResumeState(refused=str(error))
            return f"not resuming: {error}"
        return None

    def start(
        self,
        observer: Observer,
        config: ObserverConfig,
        first_stamp_ns: int,
        origin_ns: int | None,
    ) -> ResumeOutcome | None:
        """At the first detection (stamp ``first_stamp_ns``, the grid's origin ``origin_ns``
        if fixed): continue the checkpoint's tracks in ``observer``, or say why not (then they
        start again); None when no checkpoint is pending."""
        checkpoint, self.pending = self.pending, None
        if checkpoint is None:
            return None
        problem = checkpoints.resume_problem(
            checkpoint, config, first_stamp_ns, self.max_age_ns, origin_ns
        )
        discard = False
        if problem is None:
            try:
                checkpoints.restore(observer, checkpoint)
            except checkpoints.CheckpointError as error:
                problem, discard = str(error), True
        if problem is not None:
            self.state = ResumeState(refused=problem)
            return ResumeOutcome(
                False,
                f"not resuming from {self.path}: {problem}; tracks start again",
                discard_observer=discard,
            )
        t_c = (checkpoint.stamp_ns - checkpoint.origin_ns) / NS_PER_S
        age = (first_stamp_ns - checkpoint.stamp_ns) / NS_PER_S
        self.state = ResumeState(True, t_c, age)
        return ResumeOutcome(
            True,
            f"resumed the tracks of t = {t_c:.3f} s from {self.path} ({age:.3f} s "
            "before the first detection): local filters, cross-covariances, fusion and health "
            "state, the commands sent; not restored: detections the previous observer had "
            "taken for samples it had not fused, its counters",
            checkpoint.origin_ns,
            checkpoint.stamp_ns,
        )

    def write(self, observer: Observer, origin_ns: int | None, stamp_ns: int) -> str | None:
        """Write the tracks' state after the sample at ``stamp_ns``; the error as a log line
        when the file could not be written (nothing without a path or a time origin)."""
        if self.path is None or origin_ns is None:
            return None
        try:
            checkpoints.write(self.path, checkpoints.capture(observer, origin_ns, stamp_ns))
        except OSError as error:
            return f"checkpoint not written: {error}"
        return None
