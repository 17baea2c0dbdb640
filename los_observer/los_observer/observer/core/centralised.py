"""Centralised EKF: one filter over the stacked measurements of every sensor at each step,
for M runs at once (one run in the node).

It uses all raw measurements, so it is the optimal reference that the fusion of local
filters is measured against.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_interfaces_py.measurement import STATE_DIM
from los_observer.observer.core import ekf
from los_observer.observer.core.ncv import process_noise, transition_matrix

Array = NDArray[np.float64]


class CentralisedEKF:
    """EKF over the stacked measurements of sensors with known positions (N, 2), noise std
    ``sigmas`` (N, 2) = [sigma_range, sigma_bearing], for ``runs`` runs."""

    def __init__(self, positions: Array, sigmas: Array, accel_std: float, runs: int = 1,
                 innovation_gate: float = 0.0) -> None:
        self.positions, self.sigmas = np.asarray(positions, dtype=float), np.asarray(sigmas, dtype=float)
        self.noise = np.stack([np.diag(s**2) for s in self.sigmas])            # (N, 2, 2)
        self.accel_std, self.gate = float(accel_std), float(innovation_gate)
        self.x = np.full((runs, STATE_DIM), np.nan)
        self.p = np.full((runs, STATE_DIM, STATE_DIM), np.nan)
        self.gated = np.zeros(runs, dtype=np.int64)
        self.initialised = False

    def start(self, z: Array, reported: NDArray[np.bool_], velocity_std: float) -> None:
        """Start from the information-weighted mean of the reporting sensors' one-point
        starts; with one sensor, the same start as its local EKF."""
        starts = [ekf.one_point_start(z[:, i], self.positions[i], *self.sigmas[i], velocity_std)
                  for i in np.flatnonzero(reported)]
        self.x, self.p = ekf.information_weighted_start(starts, velocity_std)
        self.initialised = True

    def predict(self, dt: float) -> None:
        self.x, self.p = ekf.predict(self.x, self.p, transition_matrix(dt), process_noise(dt, self.accel_std))

    def update(self, z: Array, reported: NDArray[np.bool_]) -> None:
        """One stacked update per run over the reporting sensors that pass the chi-square gate
        (each against the prediction); runs are grouped by which sensors passed (nearly
        always all of them)."""
        order = np.flatnonzero(reported)
        if not len(order):
            return
        runs = z.shape[0]
        accept = np.ones((runs, len(order)), dtype=bool)
        if self.gate > 0.0:
            for a, i in enumerate(order):
                distance = ekf.innovation_distance(self.x, self.p, z[:, i], self.positions[i], self.noise[i])
                accept[:, a] = distance <= self.gate
            self.gated += np.sum(~accept, axis=1)
        for pattern in np.unique(accept, axis=0):
            members = np.flatnonzero(np.all(accept == pattern, axis=1))
            sensors = order[pattern]
            if not len(sensors):
                continue
            r = np.zeros((2 * len(sensors), 2 * len(sensors)))
            for a, i in enumerate(sensors):
                r[2 * a:2 * a + 2, 2 * a:2 * a + 2] = self.noise[i]
            self.x[members], self.p[members], _ = ekf.update(
                self.x[members], self.p[members], z[members][:, sensors].reshape(len(members), -1),
                self.positions[sensors], r)

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.x, self.p, self.gated = self.x[mask], self.p[mask], self.gated[mask]
