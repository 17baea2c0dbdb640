"""What one tracker step produced (``TrackStep``): for M runs, every per-run field with a
leading runs axis; ``run(m)`` is the same type for run m alone (those fields without it)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core.fusion import FusedEstimate

Array = NDArray[np.float64]


@dataclass(frozen=True)
class TrackStep:
    """One tracker step, states [x, vx, y, vy] (the first four of the tracker's d states;
    ``full_*`` hold all d, for the predictor). Shapes for M runs; ``run(m)`` drops the M."""

    t: float
    fused_state: Array  # (M, 4)
    fused_covariance: Array  # (M, 4, 4)
    weights: Array  # (M, N)
    fallback: NDArray[np.bool_]  # (M,) fusion failed; the best local estimate was used
    local_states: Array  # (M, N, 4); NaN for filters not yet started
    local_covariances: Array  # (M, N, 4, 4)
    reported: NDArray[np.bool_]  # (N,) which sensors reported (the same in every run)
    centralised_state: Array | None  # (M, 4), None without a started centralised EKF
    centralised_covariance: Array | None
    full_state: Array  # (M, d)
    full_covariance: Array  # (M, d, d)
    mode_probabilities: Array  # (M, r) of the fused estimate
    in_fusion: NDArray[np.bool_] | None = None  # (M, N) the sensors in each run's fusion

    #: The fields without a runs axis.
    SHARED = ("t", "reported")

    @property
    def fused(self) -> FusedEstimate:
        """The fused state, covariance and weights together."""
        return FusedEstimate(self.fused_state, self.fused_covariance, self.weights)

    def run(self, m: int) -> TrackStep:
        """Run m's step alone: every per-run field at m (views of this step's arrays)."""
        per_run: dict[str, Any] = {
            name: None if value is None else value[m]
            for name, value in self.__dict__.items()
            if name not in self.SHARED
        }
        return replace(self, **per_run)
