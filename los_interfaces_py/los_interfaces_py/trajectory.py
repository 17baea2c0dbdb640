"""A recorded target trajectory: a CSV file of rows ``t,x,y``, read, checked and interpolated
(pure, numpy and scipy).

The file: a header line ``t,x,y``, then one row per sample, three numbers (t [s], x and y [m]
in map); blank lines are skipped. The times must increase strictly and are shifted so that the
first row is t = 0 (a recording's own clock, e.g. ROS time, can be used as it is). At least 2
rows for ``linear``, 4 for ``cubic``. Every problem is one line naming the file and the row:
``track.csv, row 3 (line 4): t = 0.2 does not increase (the row before: 0.2)``.

Between the rows (``interpolation``):

- ``cubic`` (the default): scipy's CubicSpline through the rows with not-a-knot ends; the
  velocity is the spline's derivative (continuous, as is the position).
- ``linear``: straight segments from row to row at constant velocity, the segment's; a row
  starts its segment (at a row's time the velocity is the next segment's).

Past the last row the target goes straight on with the velocity it has there. The heading is
the velocity's direction; where the speed is 0 (a ``linear`` segment between two equal rows) it
is the heading of the last segment the target moved along (the first one's before it ever
moved; 0 if it never moves).

The scenario loader reads the file (``load``) to check it, for the target's start and for its
top speed ``max_speed`` (v_T of Assumption 3.1: over the whole interpolant, between the rows
too); ``los_target_sim.core.motion.TrajectoryMotion`` evaluates it.
"""

from __future__ import annotations

import functools
import math
import os
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

HEADER = ("t", "x", "y")
INTERPOLATIONS = ("linear", "cubic")
#: The fewest rows of each interpolation (a not-a-knot cubic needs four).
MIN_ROWS = {"linear": 2, "cubic": 4}


class TrajectoryError(ValueError):
    """A trajectory file is missing, unreadable or invalid; one line naming the file (and row)."""


def _row(fields: list[str], where: str) -> tuple[float, float, float]:
    if len(fields) != len(HEADER):
        raise TrajectoryError(f"{where}: expected 3 numbers t,x,y, got {len(fields)} fields")
    values = []
    for name, text in zip(HEADER, fields, strict=True):
        try:
            value = float(text)
        except ValueError:
            raise TrajectoryError(f"{where}: {name} = {text.strip()!r} is not a number") from None
        if not math.isfinite(value):
            raise TrajectoryError(f"{where}: {name} = {text.strip()} is not a finite number")
        values.append(value)
    return values[0], values[1], values[2]


def parse(text: str, source: str) -> NDArray[np.float64]:
    """The rows of a trajectory file's text as an (n, 3) array [t, x, y], t shifted to start at
    0; TrajectoryError naming ``source`` and the row."""
    lines = [(n, line) for n, line in enumerate(text.splitlines(), start=1) if line.strip()]
    if not lines:
        raise TrajectoryError(f"{source}: empty, expected the header t,x,y and rows")
    n, header = lines[0]
    if tuple(name.strip() for name in header.split(",")) != HEADER:
        raise TrajectoryError(f"{source}, line {n}: expected the header t,x,y, got {header!r}")
    where = [f"{source}, row {i} (line {n})" for i, (n, _) in enumerate(lines[1:], start=1)]
    rows = np.array(
        [_row(line.split(","), at) for (_, line), at in zip(lines[1:], where, strict=True)],
        dtype=float,
    ).reshape(-1, 3)
    recorded = rows[:, 0].copy()
    rows[:, 0] -= recorded[0] if len(rows) else 0.0
    for i in np.flatnonzero(np.diff(rows[:, 0]) <= 0.0):
        raise TrajectoryError(
            f"{where[i + 1]}: t = {float(recorded[i + 1])!r} does not increase (the row "
            f"before: {float(recorded[i])!r}); t must increase strictly"
        )
    return rows


def read(path: str | Path) -> NDArray[np.float64]:
    """The rows of a trajectory file (``parse``); TrajectoryError when it cannot be read."""
    try:
        text = Path(path).read_text()
    except (OSError, UnicodeDecodeError) as error:
        reason = error.strerror if isinstance(error, OSError) and error.strerror else error
        raise TrajectoryError(f"{path}: cannot be read: {reason}") from None
    return parse(text, str(path))


class Trajectory:
    """The interpolant through a trajectory's rows (``rows``: (n, 3) [t, x, y], t from 0)."""

    def __init__(self, rows: NDArray[np.float64], interpolation: str, source: str) -> None:
        if interpolation not in INTERPOLATIONS:
            raise TrajectoryError(
                f"interpolation: expected one of {', '.join(INTERPOLATIONS)}, "
                f"got {interpolation!r}"
            )
        if len(rows) < MIN_ROWS[interpolation]:
            raise TrajectoryError(
                f"{source}: {len(rows)} rows, {interpolation} interpolation needs at least "
                f"{MIN_ROWS[interpolation]}"
            )
        self.rows, self.interpolation = np.asarray(rows, dtype=float), interpolation
        self.times, self.points = self.rows[:, 0], self.rows[:, 1:]
        chords = np.diff(self.points, axis=0)
        self.segment_velocities = chords / np.diff(self.times)[:, None]
        self._still_headings = _still_headings(chords)
        self._spline: Any = None
        if interpolation == "cubic":
            from scipy.interpolate import CubicSpline  # here: scipy takes long to import

            self._spline = CubicSpline(self.times, self.points, bc_type="not-a-knot")
            self.end_point = np.asarray(self._spline(self.times[-1]), dtype=float)
            self.end_velocity = np.asarray(self._spline(self.times[-1], 1), dtype=float)
        else:
            self.end_point, self.end_velocity = self.points[-1], self.segment_velocities[-1]
        self.max_speed = self._max_speed()

    @property
    def start(self) -> tuple[float, float]:
        """The position at t = 0 (the first row)."""
        return (float(self.points[0, 0]), float(self.points[0, 1]))

    @property
    def duration(self) -> float:
        """The last row's time [s]; the target goes straight on after it."""
        return float(self.times[-1])

    def _max_speed(self) -> float:
        """The largest speed over the whole interpolant (constant past the last row)."""
        if self._spline is None:
            return float(np.max(np.hypot(*self.segment_velocities.T)))
        from scipy.interpolate import PPoly

        c = self._spline.c  # (4, segments, 2), highest power first
        a, b, d = 3.0 * c[0], 2.0 * c[1], c[2]  # each axis's velocity a s^2 + b s + d
        squared = np.stack([a * a, 2.0 * a * b, b * b + 2.0 * a * d, 2.0 * b * d, d * d]).sum(
            axis=-1
        )  # speed^2, a quartic per segment
        roots = PPoly(squared, self.times).derivative().roots(extrapolate=False)
        candidates = np.concatenate([self.times, roots[np.isfinite(roots)]])
        return float(np.max(np.hypot(*np.asarray(self._spline(candidates, 1)).T)))

    def evaluate(self, t: float) -> tuple[float, float, float, float, float]:
        """x, y [m], vx, vy [m/s] and heading [rad] at time t >= 0."""
        segment = min(int(np.searchsorted(self.times, t, side="right")) - 1, len(self.times) - 2)
        if t >= self.times[-1]:
            position = self.end_point + self.end_velocity * (t - self.times[-1])
            velocity = self.end_velocity
        elif self._spline is None:
            velocity = self.segment_velocities[segment]
            position = self.points[segment] + velocity * (t - self.times[segment])
        else:
            position, velocity = self._spline(t), self._spline(t, 1)
        vx, vy = float(velocity[0]), float(velocity[1])
        heading = math.atan2(vy, vx) if vx or vy else float(self._still_headings[segment])
        return float(position[0]), float(position[1]), vx, vy, heading


def _still_headings(chords: NDArray[np.float64]) -> NDArray[np.float64]:
    """Per segment, the heading of the last segment moved along up to it (the first moving
    one's before; 0 when none moves)."""
    moving = np.hypot(chords[:, 0], chords[:, 1]) > 0.0
    if not moving.any():
        return np.zeros(len(chords))
    last = np.maximum.accumulate(np.where(moving, np.arange(len(chords)), -1))
    last[last < 0] = int(np.argmax(moving))
    return np.asarray(np.arctan2(chords[last, 1], chords[last, 0]))


@functools.lru_cache(maxsize=16)
def _load(path: str, interpolation: str, signature: tuple[int, int]) -> Trajectory:
    del signature  # part of the cache key only: an edited file is read again
    return Trajectory(read(path), interpolation, path)


def load(path: str | Path, interpolation: str = "cubic") -> Trajectory:
    """The trajectory of a file (read once per file version: the loader, the scenario's
    speed and start, and the motion model share it); TrajectoryError naming the file."""
    try:
        stat = os.stat(path)
    except OSError as error:
        raise TrajectoryError(f"{path}: cannot be read: {error.strerror or error}") from None
    return _load(str(path), str(interpolation), (stat.st_mtime_ns, stat.st_size))
