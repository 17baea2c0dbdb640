"""Centralised filter: one IMM (one EKF with the paper's single NCV model) over the stacked
measurements of every sensor at each step, for M runs at once (one run in the node).

It uses all raw measurements, so it is the optimal reference that the fusion of local
filters is measured against.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core import converted, ekf, imm, linalg, noise_scale, track_loss
from los_observer.observer.core.imm import KnownMotion, ModelSet, NcvModel

Array = NDArray[np.float64]


class CentralisedEKF:
    """The filter over the stacked measurements of sensors with known positions (N, 2), noise
    std ``sigmas`` (N, 2) = [sigma_range, sigma_bearing], for ``runs`` runs."""

    def __init__(
        self,
        positions: Array,
        sigmas: Array,
        accel_std: float,
        runs: int = 1,
        innovation_gate: float = 0.0,
        models: ModelSet | None = None,
        reset_after: int = 0,
        converted_within: float = 0.0,
    ) -> None:
        self.positions, self.sigmas = (
            np.asarray(positions, dtype=float),
            np.asarray(sigmas, dtype=float),
        )
        self.noise = np.stack([np.diag(s**2) for s in self.sigmas])  # (N, 2, 2)
        self.models = models if models is not None else ModelSet((NcvModel(float(accel_std)),))
        r, d = self.models.r, self.models.dim
        self.gate = float(innovation_gate)
        self.xs = np.full((runs, r, d), np.nan)
        self.ps = np.full((runs, r, d, d), np.nan)
        self.mu = np.full((runs, r), np.nan)
        self.gated = np.zeros(runs, dtype=np.int64)
        # track loss (``track_loss``): reports in a row whose every detection was gated out
        self.reset_after, self.misses = int(reset_after), np.zeros(runs, dtype=np.int64)
        self.resets = np.zeros(runs, dtype=np.int64)  # starts again so far, per run
        self.converted_within = float(converted_within)  # ``converted.near``; 0: never
        self.velocity_std = 0.0  # the start's velocity prior (``start``)
        self.initialised = False
        self._last_dt: float | None = None

    def combined(self) -> tuple[Array, Array]:
        """The combined estimate (M, d) and its covariance (M, d, d)."""
        return imm.combine(self.mu, self.xs, self.ps)

    def set_state(self, x: Array, p: Array) -> None:
        """Start every model of every run at (x (M, d), P (M, d, d))."""
        self.xs = np.repeat(np.asarray(x, dtype=float)[:, None], self.models.r, axis=1)
        self.ps = np.repeat(np.asarray(p, dtype=float)[:, None], self.models.r, axis=1)
        self.mu = np.tile(np.asarray(self.models.initial, dtype=float), (self.xs.shape[0], 1))
        self.initialised = True

    def start(self, z: Array, reported: NDArray[np.bool_], velocity_std: float) -> None:
        """Start from the information-weighted mean of the reporting sensors' one-point
        starts; with one sensor, the same start as its local EKF."""
        self.velocity_std = float(velocity_std)
        self.set_state(*self._one_point_start(z, reported))

    def _one_point_start(self, z: Array, reported: NDArray[np.bool_]) -> tuple[Array, Array]:
        starts = [
            ekf.one_point_start(
                z[:, i], self.positions[i], self.sigmas[i, 0], self.sigmas[i, 1], self.velocity_std
            )
            for i in np.flatnonzero(reported)
        ]
        return self.models.embed_start(*ekf.information_weighted_start(starts, self.velocity_std))

    def _start_again(self, z: Array, reported: NDArray[np.bool_], runs: NDArray[np.bool_]) -> None:
        """Start the track again in ``runs`` (M,) from this report (``track_loss``)."""
        x, p = self._one_point_start(z, reported)
        self.xs[runs] = x[runs, None]
        self.ps[runs] = p[runs, None]
        self.mu[runs] = np.asarray(self.models.initial, dtype=float)
        self.resets += runs

    def predict(
        self, dt: float, known: KnownMotion | None = None, scale: Array | None = None
    ) -> None:
        """The time update over dt; ``scale`` (M,) scales Q (``noise_scale``: the local
        filters' estimate, so that the reference assumes what they assume)."""
        c, x0, p0 = imm.mix(self.mu, self.models.markov(dt), self.xs, self.ps)
        self.xs, self.ps, _, q = self.models.predict(x0, p0, dt, known)
        if scale is not None:
            self.ps, _ = noise_scale.scaled(self.ps, q, scale)
        self.mu = c

    def update(
        self, z: Array, reported: NDArray[np.bool_], usable: NDArray[np.bool_] | None = None
    ) -> None:
        """One stacked update per run over the reporting sensors that are ``usable`` (M, N)
        (default all; the health monitor's verdict) and pass the chi-square gate (each against
        the prediction); runs are grouped by which sensors passed (nearly always all of them)."""
        order = np.flatnonzero(reported)
        if not len(order):
            return
        usable = (
            np.ones((z.shape[0], len(order)), dtype=bool)
            if usable is None
            else np.asarray(usable, dtype=bool)[:, order]
        )
        accept = usable.copy()
        near = np.zeros(usable.shape, dtype=bool)  # ``converted.near``
        if self.gate > 0.0 or self.converted_within > 0.0:
            mean, cov = self.combined()
            near = converted.near(
                z[:, order], self.sigmas[order, 0], cov[:, None], self.converted_within
            )
        if self.gate > 0.0:
            for a, i in enumerate(order):
                distance = ekf.innovation_distance(
                    mean, cov, z[:, i], self.positions[i], self.noise[i], near[:, a]
                )
                accept[:, a] &= distance <= self.gate
            self.gated += np.sum(usable & ~accept, axis=1)
        for pattern, members in linalg.patterns(accept):
            if pattern.any():
                self._stacked_update(members, order[pattern], z, near[members][:, pattern])
        if self.gate > 0.0:
            judged: NDArray[np.bool_] = np.any(usable, axis=1)
            rejected: NDArray[np.bool_] = judged & ~np.any(accept, axis=1)
            self.misses, lost = track_loss.rows_of_misses(
                self.misses, judged, rejected, self.reset_after
            )
            if lost.any():
                self._start_again(z, reported, lost)

    def _stacked_update(
        self,
        members: NDArray[np.int64] | slice,
        sensors: NDArray[np.int64],
        z: Array,
        near: NDArray[np.bool_],
    ) -> None:
        r = np.zeros((2 * len(sensors), 2 * len(sensors)))
        for a, i in enumerate(sensors):
            r[2 * a : 2 * a + 2, 2 * a : 2 * a + 2] = self.noise[i]
        picked = z[members][:, sensors]
        stacked = picked.reshape(picked.shape[0], 1, -1)
        out = ekf.update_full(
            self.xs[members],
            self.ps[members],
            stacked,
            self.positions[sensors],
            r,
            converted=near[:, None] if near.any() else None,
        )
        if self.models.r > 1:
            nis = ekf.normalised_innovation(out.residual, out.s)
            self.mu[members] = imm.mode_posterior(
                self.mu[members], imm.gaussian_log_likelihood(nis, out.s)
            )
        self.xs[members], self.ps[members] = out.x, out.p

    def keep(self, mask: NDArray[np.bool_]) -> None:
        """Drop the runs where ``mask`` is False."""
        self.xs, self.ps, self.mu, self.gated = (
            self.xs[mask],
            self.ps[mask],
            self.mu[mask],
            self.gated[mask],
        )
        self.misses, self.resets = self.misses[mask], self.resets[mask]
