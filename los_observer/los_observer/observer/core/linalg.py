"""The core's LAPACK calls (inverse, solve, symmetric eigen-decomposition) on float64 stacks,
without numpy.linalg's Python wrappers.

Each function calls the gufunc that ``numpy.linalg`` calls (``numpy.linalg._umath_linalg``,
the same LAPACK routine with the same signature), under the same error state, so a singular
matrix still raises ``LinAlgError``: the results are bit for bit those of ``np.linalg.inv``,
``np.linalg.solve`` and ``np.linalg.eigh``. What is left out is the wrappers' argument
handling (array conversion, type promotion, shape checks), which at the core's sizes (2 x 2
to 8 x 8 matrices, one run in the node) costs several times the LAPACK call. The arguments
must be float64 arrays of stacked square matrices (``b`` of ``solve`` a stack of matrices,
not a vector). Where numpy does not have the private module, numpy.linalg is used.
"""

from __future__ import annotations

import functools
from typing import Any, cast

import numpy as np
from numpy.typing import NDArray

_umath_linalg: Any
try:  # the gufuncs behind numpy.linalg
    from numpy.linalg import _umath_linalg
except ImportError:  # pragma: no cover - another numpy layout: the public functions
    _umath_linalg = None

Array = NDArray[np.float64]


def _raise_singular(err: object, flag: object) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _raise_nonconvergence(err: object, flag: object) -> None:
    raise np.linalg.LinAlgError("Eigenvalues did not converge")


def _errors(call) -> np.errstate:
    """numpy.linalg's error state: an invalid result raises (``call``), the rest is quiet."""
    return np.errstate(call=call, invalid="call", over="ignore", divide="ignore", under="ignore")


def inv(a: Array) -> Array:
    """``np.linalg.inv(a)`` of float64 (..., n, n)."""
    if _umath_linalg is None:  # pragma: no cover
        return cast(Array, np.linalg.inv(a))
    with _errors(_raise_singular):
        return _umath_linalg.inv(a, signature="d->d")


def solve(a: Array, b: Array) -> Array:
    """``np.linalg.solve(a, b)`` of float64 (..., n, n) and (..., n, k)."""
    if _umath_linalg is None:  # pragma: no cover
        return cast(Array, np.linalg.solve(a, b))
    with _errors(_raise_singular):
        return _umath_linalg.solve(a, b, signature="dd->d")


def eigh(a: Array) -> tuple[Array, Array]:
    """``np.linalg.eigh(a)`` (lower triangle) of float64 (..., n, n): (eigenvalues ascending
    (..., n), eigenvectors (..., n, n))."""
    if _umath_linalg is None:  # pragma: no cover
        w, v = np.linalg.eigh(a)
        return w, v
    with _errors(_raise_nonconvergence):
        return _umath_linalg.eigh_lo(a, signature="d->dd")


def frozen(a: Array) -> Array:
    """``a`` made read-only: a constant kept across steps (a model's matrices, an identity)."""
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=16)
def identity(d: int) -> Array:
    """The d x d identity, read-only."""
    return frozen(np.eye(d))


def repeated(a: Array, lead: tuple[int, ...]) -> Array:
    """A new (lead..., *a.shape) array of copies of ``a`` (``np.broadcast_to(a, ...).copy()``
    without broadcast_to's iterator set-up)."""
    out = np.empty(lead + a.shape)
    out[...] = a
    return out


def whole(index: NDArray[np.intp], n: int) -> slice | NDArray[np.intp]:
    """What selects ``index`` (sorted, distinct indices into n) along an axis: ``slice(None)``
    when it is all n (a view instead of a copy: write through it only on purpose)."""
    return slice(None) if len(index) == n else index
