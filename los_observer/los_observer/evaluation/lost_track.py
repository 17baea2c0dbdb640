"""Lost tracks in a batch of runs (issue 20's goal "no lost track"): a run has lost its target
track when the fused position error stays above ``LOST_SIGMAS`` sqrt(tr P_pos), or above
``LOST_METRES``, for more than ``LOST_SECONDS`` in a row (from the skip on, while the run is
active)."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import X, Y
from los_observer.simulation.batch import BatchResult

LOST_SIGMAS = 5.0
LOST_METRES = 10.0
LOST_SECONDS = 2.0


def off_track(result: BatchResult, skip_steps: int) -> NDArray[np.bool_]:
    """(M, K): the fused target estimate is off (error above LOST_SIGMAS sqrt(tr P_pos) or
    LOST_METRES) at step k of run m (False before the skip, after the run, or unknown)."""
    history = result.history
    error = history.target.fused[..., [X, Y]] - history.target_true[None, :, [X, Y]]
    cov = history.target.fused_cov
    with np.errstate(invalid="ignore"):
        distance = np.hypot(error[..., 0], error[..., 1])
        spread = np.sqrt(cov[..., X, X] + cov[..., Y, Y])
        off = (distance > LOST_SIGMAS * spread) | (distance > LOST_METRES)
    counted = history.active & np.isfinite(distance)
    counted[:, :skip_steps] = False
    return off & counted


def longest_spell(off: NDArray[np.bool_]) -> NDArray[np.int64]:
    """(M,): the most consecutive True steps of each row of ``off`` (M, K)."""
    best = np.zeros(off.shape[0], dtype=np.int64)
    current = np.zeros(off.shape[0], dtype=np.int64)
    for k in range(off.shape[1]):
        current = np.where(off[:, k], current + 1, 0)
        best = np.maximum(best, current)
    return best


def lost_runs(result: BatchResult, skip_steps: int) -> int:
    """How many runs lost the target track for more than LOST_SECONDS."""
    spell = longest_spell(off_track(result, skip_steps)) * result.scenario.sample_time
    return int(np.sum(spell > LOST_SECONDS))
