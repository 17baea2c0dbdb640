"""Coordinated-turn (CT) model with the turn rate in the state, X = [x, vx, y, vy, omega]
(the five-state form of EQUATIONS.md, "Beyond the paper"), over leading axes (runs, sensors):

    x'   = x + vx sin(w)/omega - vy (1 - cos w)/omega        w = omega T
    vx'  = vx cos w - vy sin w
    y'   = y + vx (1 - cos w)/omega + vy sin(w)/omega
    vy'  = vx sin w + vy cos w
    omega' = omega

Near omega = 0 the ratios take their series (the limit is the NCV model (29)). Process noise:
white acceleration q on (x, y) through G, as in (29), and a turn-rate random walk of
``turn_rate_std`` [rad/s^2] (omega changes by N(0, (turn_rate_std T)^2) per step).

``ncv5_*`` is the NCV model (29) in the same five states, with omega' = 0 (no turn), so that
an IMM can mix the two.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from los_observer.observer.core.ncv import process_noise, transition_matrix

Array = NDArray[np.float64]
CT_DIM = 5
OMEGA = 4
SMALL_TURN = 1e-4  # [rad] |omega T| below this takes the series of the ratios


def _ratios(omega: Array, dt: float) -> tuple[Array, Array, Array, Array]:
    """s = sin(w)/omega, c = (1 - cos w)/omega and their derivatives by omega (w = omega T)."""
    w = omega * dt
    small = np.abs(w) < SMALL_TURN
    safe = np.where(small, 1.0, omega)
    sin_w, cos_w = np.sin(w), np.cos(w)
    s = np.where(small, dt - omega**2 * dt**3 / 6.0, sin_w / safe)
    c = np.where(small, omega * dt**2 / 2.0 - omega**3 * dt**4 / 24.0, (1.0 - cos_w) / safe)
    ds = np.where(small, -omega * dt**3 / 3.0, (dt * cos_w * safe - sin_w) / safe**2)
    dc = np.where(
        small, dt**2 / 2.0 - omega**2 * dt**4 / 8.0, (dt * sin_w * safe - (1.0 - cos_w)) / safe**2
    )
    return s, c, ds, dc


def ct_transition(x: Array, dt: float) -> Array:
    """f(X) of the CT model for states (..., 5)."""
    vx, vy, omega = x[..., 1], x[..., 3], x[..., OMEGA]
    s, c, _, _ = _ratios(omega, dt)
    w = omega * dt
    out = np.empty_like(x)
    out[..., 0] = x[..., 0] + vx * s - vy * c
    out[..., 1] = vx * np.cos(w) - vy * np.sin(w)
    out[..., 2] = x[..., 2] + vx * c + vy * s
    out[..., 3] = vx * np.sin(w) + vy * np.cos(w)
    out[..., OMEGA] = omega
    return out


def ct_jacobian(x: Array, dt: float) -> Array:
    """df/dX (..., 5, 5) of the CT model at states (..., 5)."""
    vx, vy, omega = x[..., 1], x[..., 3], x[..., OMEGA]
    s, c, ds, dc = _ratios(omega, dt)
    w = omega * dt
    sin_w, cos_w = np.sin(w), np.cos(w)
    jac = np.zeros(x.shape + (CT_DIM,))
    jac[..., 0, 0] = jac[..., 2, 2] = jac[..., OMEGA, OMEGA] = 1.0
    jac[..., 0, 1], jac[..., 0, 3], jac[..., 0, OMEGA] = s, -c, vx * ds - vy * dc
    jac[..., 1, 1], jac[..., 1, 3], jac[..., 1, OMEGA] = (
        cos_w,
        -sin_w,
        -dt * (vx * sin_w + vy * cos_w),
    )
    jac[..., 2, 1], jac[..., 2, 3], jac[..., 2, OMEGA] = c, s, vx * dc + vy * ds
    jac[..., 3, 1], jac[..., 3, 3], jac[..., 3, OMEGA] = (
        sin_w,
        cos_w,
        dt * (vx * cos_w - vy * sin_w),
    )
    return jac


def ct_process_noise(dt: float, accel_std: float, turn_rate_std: float) -> Array:
    """Q (5, 5): G q^2 G^T on [x, vx, y, vy] and (turn_rate_std T)^2 on omega."""
    q = np.zeros((CT_DIM, CT_DIM))
    q[:4, :4] = process_noise(dt, accel_std)
    q[OMEGA, OMEGA] = (turn_rate_std * dt) ** 2
    return q


def ncv5_transition_matrix(dt: float) -> Array:
    """F (5, 5): the NCV model (29) on [x, vx, y, vy] and omega' = 0."""
    f = np.zeros((CT_DIM, CT_DIM))
    f[:4, :4] = transition_matrix(dt)
    return f


def ncv5_process_noise(dt: float, accel_std: float, omega_std: float = 1e-3) -> Array:
    """Q (5, 5): (29)'s G q^2 G^T and a small variance on omega (0 +- omega_std [rad/s])."""
    q = np.zeros((CT_DIM, CT_DIM))
    q[:4, :4] = process_noise(dt, accel_std)
    q[OMEGA, OMEGA] = omega_std**2
    return q
