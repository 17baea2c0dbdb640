"""The state of one tracker's bank of N local filters over M runs (``FilterBank``), what a
step touches of it (``Selection``) and one phase's local estimates (``ModeStates``). The
tracker's phases (``local_update``, ``filter_start``, ``sensor_check``, ``bank_fusion``) read
and write these instead of tuples and index sets.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core import imm, linalg

Array = NDArray[np.float64]


@dataclass
class FilterBank:
    """N local filters (IMM over r modes in d states) for M runs: every array a checkpoint
    keeps (``STATE``), written in place by the tracker's phases."""

    x: Array  # (M, N, r, d) each filter's mode states; NaN before its start
    p: Array  # (M, N, r, d, d)
    mu: Array  # (M, N, r) mode probabilities
    cross: Array  # (M, N, N, d, d) P_ij of the combined estimates, i != j
    factors: Array  # (M, N, d, d) L_i = I - K_i H_i of the last step
    nis: Array  # (M, N) y^T S^-1 y of each sensor's last measurement
    reference_nis: Array  # (M, N) ... against the fused prediction of the others in
    started: NDArray[np.bool_]  # (N,) which filters have started (the same in every run)
    local_gated: NDArray[np.int64]  # (M,) measurements rejected at the gate so far
    fusion_failures: NDArray[np.int64]  # (M,) steps whose fusion fell back to one filter
    misses: NDArray[np.int64]  # (M, N) reports in a row the gate rejected (``track_loss``)
    resets: NDArray[np.int64]  # (M, N) times each filter lost its track and started again
    noise_scale: Array  # (M,) the scale of every filter's Q (``noise_scale``); 1: the file's
    noise_evidence: Array  # (M, W) its window's evidence, one entry per step with reports
    noise_weight: Array  # (M, W) ... and weight (W = 0: the file's process noise as it is)
    noise_variance: Array  # (M, W) ... and the evidence's variance

    @classmethod
    def empty(cls, runs: int, n: int, r: int, d: int, noise_window: int = 0) -> FilterBank:
        """M runs of N filters not yet started; ``noise_window`` steps of process-noise
        evidence (0: the file's process noise, never scaled)."""
        return cls(
            x=np.full((runs, n, r, d), np.nan),
            p=np.full((runs, n, r, d, d), np.nan),
            mu=np.full((runs, n, r), np.nan),
            cross=np.zeros((runs, n, n, d, d)),
            factors=np.broadcast_to(np.eye(d), (runs, n, d, d)).copy(),
            nis=np.full((runs, n), np.nan),
            reference_nis=np.full((runs, n), np.nan),
            started=np.zeros(n, dtype=bool),
            local_gated=np.zeros(runs, dtype=np.int64),
            fusion_failures=np.zeros(runs, dtype=np.int64),
            misses=np.zeros((runs, n), dtype=np.int64),
            resets=np.zeros((runs, n), dtype=np.int64),
            noise_scale=np.ones(runs),
            noise_evidence=np.zeros((runs, noise_window)),
            noise_weight=np.zeros((runs, noise_window)),
            noise_variance=np.zeros((runs, noise_window)),
        )

    @property
    def adaptive(self) -> bool:
        """Whether the process noise is estimated online (a window of at least one step)."""
        return bool(self.noise_evidence.shape[1])

    @property
    def runs(self) -> int:
        return int(self.x.shape[0])

    @property
    def n(self) -> int:
        return int(self.started.shape[0])

    def combined(self) -> tuple[Array, Array]:
        """Each filter's combined estimate (M, N, d) and covariance (M, N, d, d)."""
        return imm.combine(self.mu, self.x, self.p)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        for name in STATE:
            if name != "started":
                setattr(self, name, getattr(self, name)[mask])


#: The names of the bank's arrays, as a checkpoint stores them (``checkpoint``).
STATE = tuple(f.name for f in fields(FilterBank))


@dataclass(frozen=True)
class Selection:
    """Which filters a step touches: ``active`` (A,) the started filters (indices into the
    N), ``updated`` (U,) the positions in ``active`` of those whose sensor reported;
    ``sensors`` = active[updated]. ``on``, ``up``, ``at`` select them along an axis
    (``linalg.whole``: a slice when it is all of them)."""

    active: NDArray[np.intp]
    updated: NDArray[np.intp]
    sensors: NDArray[np.intp]
    on: slice | NDArray[np.intp]  # the active among the N
    up: slice | NDArray[np.intp]  # the updated among the active
    at: slice | NDArray[np.intp]  # the updated among the N

    @classmethod
    def of(cls, started: NDArray[np.bool_], reported: NDArray[np.bool_]) -> Selection:
        n = len(started)
        active = started.nonzero()[0]
        on = linalg.whole(active, n)
        updated = reported[on].nonzero()[0]
        sensors = active[updated]
        return cls(
            active=active,
            updated=updated,
            sensors=sensors,
            on=on,
            up=linalg.whole(updated, len(active)),
            at=linalg.whole(sensors, n),
        )


@dataclass(frozen=True)
class ModeStates:
    """The mode states of A filters: x (M, A, r, d), P (M, A, r, d, d), probabilities
    (M, A, r)."""

    x: Array
    p: Array
    mu: Array


@dataclass(frozen=True)
class TimeUpdate:
    """The time update of the active filters: the predicted ``states`` (their ``mu`` the
    predicted mode probabilities c) and each filter's mode-weighted transition ``f``
    (M, A, d, d) and process noise ``q``."""

    states: ModeStates
    f: Array
    q: Array
