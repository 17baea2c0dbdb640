"""The core's LAPACK calls (inverse, solve, symmetric eigen-decomposition) on float64 stacks,
without numpy.linalg's Python wrappers.

Each function calls the gufunc that ``numpy.linalg`` calls (``numpy.linalg._umath_linalg``,
the same LAPACK routine with the same signature), under the same error state, so a singular
matrix still raises ``LinAlgError``: the results are bit for bit those of ``np.linalg.inv``,
``np.linalg.solve`` and ``np.linalg.eigh``. What is left out is the wrappers' argument
handling (array conversion, type promotion, shape checks), which at the core's sizes (2 x 2
to 8 x 8 matrices, one run in the node) costs several times the LAPACK call. The arguments
must be float64 arrays of stacked square matrices (``b`` of ``solve`` a stack of matrices,
not a vector). Where numpy does not have the private module, numpy.linalg is used. The error
state is built once and set as ``np.errstate`` sets it (numpy's private context variable; it
keeps the buffer size of import time, which float64 gufuncs without casts do not use).
"""

from __future__ import annotations

import functools
from typing import Any, TypeVar, cast

import numpy as np
from numpy.typing import NDArray

_umath_linalg: Any
try:  # the gufuncs behind numpy.linalg
    from numpy.linalg import _umath_linalg
except ImportError:  # pragma: no cover - another numpy layout: the public functions
    _umath_linalg = None
_extobj_contextvar: Any
_make_extobj: Any
einsum: Any
try:  # what np.einsum calls without ``optimize`` (the same C function, without the wrappers)
    from numpy._core.multiarray import c_einsum as einsum
except ImportError:  # pragma: no cover - another numpy layout: np.einsum itself
    einsum = np.einsum
try:  # what np.errstate sets: numpy's error state in a context variable
    from numpy._core.umath import _extobj_contextvar, _make_extobj
except ImportError:  # pragma: no cover - another numpy layout: np.errstate itself
    _extobj_contextvar = _make_extobj = None

Array = NDArray[np.float64]


def _raise_singular(err: object, flag: object) -> None:
    raise np.linalg.LinAlgError("Singular matrix")


def _raise_nonconvergence(err: object, flag: object) -> None:
    raise np.linalg.LinAlgError("Eigenvalues did not converge")


def _errors(call) -> np.errstate:
    """numpy.linalg's error state: an invalid result raises (``call``), the rest is quiet."""
    return np.errstate(call=call, invalid="call", over="ignore", divide="ignore", under="ignore")


def _state(call) -> object | None:
    """``_errors(call)`` as numpy's state object, built once (None without the private API)."""
    if _extobj_contextvar is None:  # pragma: no cover - another numpy layout
        return None
    return _make_extobj(call=call, invalid="call", over="ignore", divide="ignore", under="ignore")


_SINGULAR, _NONCONVERGENCE = _state(_raise_singular), _state(_raise_nonconvergence)


def _guarded(state: object | None, call, gufunc, *args: Array, signature: str):
    """``gufunc(*args)`` under ``_errors(call)``: the prebuilt ``state`` set in numpy's context
    variable, as ``np.errstate`` sets it, without building it again for every call."""
    if state is None:  # pragma: no cover - another numpy layout
        with _errors(call):
            return gufunc(*args, signature=signature)
    token = _extobj_contextvar.set(state)
    try:
        return gufunc(*args, signature=signature)
    finally:
        _extobj_contextvar.reset(token)


def inv(a: Array) -> Array:
    """``np.linalg.inv(a)`` of float64 (..., n, n)."""
    if _umath_linalg is None:  # pragma: no cover
        return cast(Array, np.linalg.inv(a))
    return _guarded(_SINGULAR, _raise_singular, _umath_linalg.inv, a, signature="d->d")


def solve(a: Array, b: Array) -> Array:
    """``np.linalg.solve(a, b)`` of float64 (..., n, n) and (..., n, k)."""
    if _umath_linalg is None:  # pragma: no cover
        return cast(Array, np.linalg.solve(a, b))
    return _guarded(_SINGULAR, _raise_singular, _umath_linalg.solve, a, b, signature="dd->d")


def eigh(a: Array) -> tuple[Array, Array]:
    """``np.linalg.eigh(a)`` (lower triangle) of float64 (..., n, n): (eigenvalues ascending
    (..., n), eigenvectors (..., n, n))."""
    if _umath_linalg is None:  # pragma: no cover
        w, v = np.linalg.eigh(a)
        return w, v
    return _guarded(
        _NONCONVERGENCE, _raise_nonconvergence, _umath_linalg.eigh_lo, a, signature="d->dd"
    )


_Frozen = TypeVar("_Frozen", bound=np.ndarray)


def frozen(a: _Frozen) -> _Frozen:
    """``a`` made read-only: a constant kept across steps (a model's matrices, an identity)."""
    a.setflags(write=False)
    return a


@functools.lru_cache(maxsize=16)
def identity(d: int) -> Array:
    """The d x d identity, read-only."""
    return frozen(np.eye(d))


@functools.lru_cache(maxsize=16)
def ones_column(n: int) -> Array:
    """The n x 1 column of ones, read-only."""
    return frozen(np.ones((n, 1)))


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


def patterns(mask: NDArray[np.bool_]):
    """(pattern, members) for each distinct row of ``mask`` (M, K), in ``np.unique``'s order:
    members indexes the runs with that row (``slice(None)`` when every run has it, the usual
    case, without ``np.unique``)."""
    if len(mask) and (mask == mask[0]).all():
        yield mask[0], slice(None)
        return
    for pattern in np.unique(mask, axis=0):
        yield pattern, np.flatnonzero(np.all(mask == pattern, axis=1))
