"""The N sensors of a tracker as arrays: positions, noise standard deviations and covariances,
and each one's one-point start of a filter from its detection."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core import ekf
from los_observer.observer.core.config import SensorModel
from los_observer.observer.core.imm import ModelSet

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SensorSet:
    positions: Array  # (N, 2)
    sigmas: Array  # (N, 2) [sigma_range, sigma_bearing]
    noise: Array  # (N, 2, 2) R_i = diag(sigmas_i^2)

    @classmethod
    def of(cls, sensors: Sequence[SensorModel]) -> SensorSet:
        sigmas = np.array([[s.sigma_range, s.sigma_bearing] for s in sensors])
        return cls(
            positions=np.array([s.position for s in sensors], dtype=float),
            sigmas=sigmas,
            noise=np.stack([np.diag(s**2) for s in sigmas]),
        )

    def one_point_start(
        self, z: Array, i: int, velocity_std: float, models: ModelSet
    ) -> tuple[Array, Array]:
        """Filter i's start (M, d), (M, d, d) from its measurements z (M, N, 2)."""
        return models.embed_start(
            *ekf.one_point_start(
                z[:, i],
                self.positions[i],
                self.sigmas[i, 0],
                self.sigmas[i, 1],
                velocity_std,
            )
        )
