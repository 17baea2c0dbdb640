"""The observer's checkpoint: what a restarted observer needs to continue its tracks instead of
starting them again from one detection (docs/design.md, "Trust").

``capture`` takes, after a fused sample, every array of the filters' state: each track's local
filters (IMM mode states, covariances and probabilities), the cross-covariances and gain
factors of the fusion, the last innovations, the health monitor's windows and verdicts, the
time of the last step, and the commands already sent (the robot's known input and the
predictor's robot position). ``restore`` puts them into a new ``Observer`` of the same
configuration; its next step predicts from the checkpoint's time to the new sample, so the
covariance grows with the gap. ``resume_problem`` says why a checkpoint must not be used:
another configuration (scenario, sensors, estimator: a hash of the ``ObserverConfig``), a
stamp at or after the first new detection (another run, or time went back), or older than
``max_age``. ``write`` / ``read``: one ``.npz`` file (no pickle), replaced atomically.

Not in a checkpoint: detections the old process had taken for samples it had not fused yet, its
counters and coasting state, commands it had not sent.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections import deque
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core import filter_bank
from los_observer.observer.core.config import ObserverConfig
from los_observer.observer.core.observer import Observer

FORMAT = "los_observer checkpoint 1"
TRACKS = ("target", "robot")


class CheckpointError(ValueError):
    """A checkpoint file that cannot be read or does not fit the observer."""


@dataclass(frozen=True)
class Checkpoint:
    fingerprint: str  # of the ObserverConfig that wrote it
    origin_ns: int  # the sample grid's origin (scenario t = 0)
    stamp_ns: int  # the last sample fused into it
    arrays: dict[str, NDArray]


def fingerprint(config: ObserverConfig) -> str:
    """A hash of everything that shapes the filters (a frozen dataclass of plain values)."""
    return hashlib.sha256(repr(config).encode()).hexdigest()[:16]


def _parts(observer: Observer):
    """(prefix, object, field names) of every stateful part of the observer."""
    for track, tracker in zip(TRACKS, (observer.target_tracker, observer.robot_tracker)):
        yield track, tracker.filters, filter_bank.STATE
        if tracker.health is not None:
            yield f"{track}.health", tracker.health, tracker.health.STATE
            yield f"{track}.health.own", tracker.health.own, tracker.health.own.STATE
            yield f"{track}.health.reference", tracker.health.reference, tracker.health.own.STATE


def capture(observer: Observer, origin_ns: int, stamp_ns: int) -> Checkpoint:
    """The observer's state after the sample at ``stamp_ns``."""
    arrays: dict[str, NDArray] = {}
    for prefix, part, names in _parts(observer):
        for name in names:
            arrays[f"{prefix}.{name}"] = np.array(getattr(part, name))
    for track, tracker in zip(TRACKS, (observer.target_tracker, observer.robot_tracker)):
        last = tracker.last_time
        arrays[f"{track}.last_time"] = np.array(np.nan if last is None else last)
    issued = list(observer.commander.issued)
    runs = observer.target_tracker.filters.runs
    arrays["commands.stamp"] = np.array([s for s, _ in issued], dtype=float)
    arrays["commands.heading"] = (
        np.stack([h for _, h in issued]) if issued else np.zeros((0, runs))
    )
    return Checkpoint(fingerprint(observer.config), int(origin_ns), int(stamp_ns), arrays)


def restore(observer: Observer, checkpoint: Checkpoint) -> None:
    """Put the checkpoint's state into ``observer`` (same configuration: ``resume_problem``)."""
    arrays = checkpoint.arrays
    for prefix, part, names in _parts(observer):
        for name in names:
            key = f"{prefix}.{name}"
            current = np.asarray(getattr(part, name))
            value = arrays.get(key)
            if value is None or value.shape != current.shape:
                raise CheckpointError(f"{key}: missing or of another shape")
            setattr(part, name, value.astype(current.dtype, copy=True))
    for track, tracker in zip(TRACKS, (observer.target_tracker, observer.robot_tracker)):
        last = float(arrays[f"{track}.last_time"])
        tracker.last_time = None if np.isnan(last) else last
    stamps, headings = arrays["commands.stamp"], arrays["commands.heading"]
    observer.commander.issued = deque(
        (float(s), np.array(h, dtype=float)) for s, h in zip(stamps, headings)
    )


def resume_problem(
    checkpoint: Checkpoint,
    config: ObserverConfig,
    first_stamp_ns: int,
    max_age_ns: int,
    origin_ns: int | None = None,
) -> str | None:
    """Why ``checkpoint`` must not be resumed from for a first detection at ``first_stamp_ns``
    by an observer whose time origin is ``origin_ns`` (None: not fixed yet, it takes the
    checkpoint's); None when it can."""
    if checkpoint.fingerprint != fingerprint(config):
        return "written by an observer of another configuration (scenario, sensors, estimator)"
    if origin_ns is not None and origin_ns != checkpoint.origin_ns:
        return "its time_origin differs from this observer's"
    age = first_stamp_ns - checkpoint.stamp_ns
    if age <= 0:
        return (
            f"its last sample ({checkpoint.stamp_ns / 1e9:.3f} s) is not before the first "
            f"detection ({first_stamp_ns / 1e9:.3f} s): another run, or time went back"
        )
    if age > max_age_ns:
        return (
            f"{age / 1e9:.3f} s older than the first detection, more than {max_age_ns / 1e9:g} s"
        )
    return None


def write(path: Path, checkpoint: Checkpoint) -> None:
    """Write ``checkpoint`` to ``path`` atomically (a reader sees the old file or the new)."""
    meta = {
        "format": FORMAT,
        "fingerprint": checkpoint.fingerprint,
        "origin_ns": checkpoint.origin_ns,
        "stamp_ns": checkpoint.stamp_ns,
    }
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        payload = {"__meta__": np.array(json.dumps(meta)), **checkpoint.arrays}
        savez: Any = np.savez  # (numpy's stub types its **kwargs as allow_pickle's bool)
        savez(f, **payload)
    os.replace(tmp, path)


def read(path: Path) -> Checkpoint:
    """The checkpoint in ``path``; CheckpointError when it is not one."""
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["__meta__"]))
            arrays = {k: data[k] for k in data.files if k != "__meta__"}
        if meta.get("format") != FORMAT:
            raise CheckpointError(f"{path}: not a {FORMAT!r} file")
        return Checkpoint(
            str(meta["fingerprint"]), int(meta["origin_ns"]), int(meta["stamp_ns"]), arrays
        )
    except (OSError, ValueError, KeyError, TypeError) as error:
        if isinstance(error, CheckpointError):
            raise
        raise CheckpointError(f"{path}: {error}") from None
