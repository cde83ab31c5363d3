"""Shared validators: every public constructor checks its arguments through these, so that a bad value
gets the same kind of message everywhere: a ``ValueError`` naming the parameter, what is allowed and
what was given.

Numbers are real Python or numpy scalars; booleans, strings and complex numbers are refused rather
than cast (``True`` is not a step size, ``"0.05"`` is not a duration).
"""

from __future__ import annotations

import numbers
import reprlib

import numpy as np


def _real(value, name: str) -> float:
    """``value`` as a float if it is a real, non-boolean number; ``ValueError`` naming ``name`` otherwise."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    return float(value)


def positive_number(value, name: str, unit: str = "") -> float:
    """A finite real number > 0 (as a float); ``unit`` is named in the message (e.g. ``"s"``)."""
    x = _real(value, name)
    if not (np.isfinite(x) and x > 0):
        raise ValueError(f"{name} must be a finite number > 0{f' ({unit})' if unit else ''}, got {value!r}")
    return x


def nonnegative_number(value, name: str, unit: str = "") -> float:
    """A finite real number >= 0 (as a float)."""
    x = _real(value, name)
    if not (np.isfinite(x) and x >= 0):
        raise ValueError(f"{name} must be a finite number >= 0{f' ({unit})' if unit else ''}, got {value!r}")
    return x


def positive_int(value, name: str) -> int:
    """An integer >= 1 (Python or numpy integer; booleans refused)."""
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Integral) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def real_array(value, name: str, shape: tuple, *, also: tuple = (), finite: bool = True, copy: bool = True):
    """A float64 array of exactly ``shape``, or of one of the shapes ``also``; its entries real (booleans, strings,
    complex refused) and, with ``finite``, finite. The one array check of the package: the envs' actions and
    the simulator's inputs go through it too (with ``copy=False``, a float64 array is returned as it is).
    The message names ``name``, the shapes allowed and what was given."""
    shapes = (tuple(shape), *(tuple(s) for s in also))
    wanted = " or ".join(str(s) for s in shapes)
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a {'finite ' if finite else ''}real array of shape {wanted}, "
                         f"got {reprlib.repr(value)}") from None  # fmt: skip
    if a.dtype.kind not in "iuf":
        given = reprlib.repr(value)
        raise ValueError(f"{name} must hold real numbers (shape {wanted}), got dtype {a.dtype} from {given}")
    if a.shape not in shapes:
        raise ValueError(f"{name} must have shape {wanted}, got {a.shape}")
    a = a.astype(np.float64, copy=copy)
    if finite and not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite (no NaN or inf), got {reprlib.repr(a.tolist())}")
    return a


def spd_matrix(value, name: str, allow_zero: bool = False) -> np.ndarray:
    """A 3-vector (read as a diagonal) or 3x3 matrix, checked symmetric and positive definite
    (positive semi-definite with ``allow_zero``); returned as a 3x3 float64 array."""
    a = np.asarray(value)
    if a.dtype.kind not in "iuf":
        raise ValueError(f"{name} must be a real 3-vector (diagonal) or 3x3 matrix, got {value!r}")
    a = a.astype(np.float64)
    if a.shape == (3,):
        a = np.diag(a)
    if a.shape != (3, 3):
        raise ValueError(f"{name} must be a 3-vector (diagonal) or a 3x3 matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be finite, got {a.tolist()}")
    if not np.allclose(a, a.T, rtol=0, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ValueError(f"{name} must be symmetric, got {a.tolist()}")
    eig = np.linalg.eigvalsh(a)
    if (eig.min() < 0) if allow_zero else (eig.min() <= 0):
        kind = "positive semi-definite" if allow_zero else "positive definite"
        raise ValueError(f"{name} must be {kind}; its eigenvalues are {eig.tolist()}")
    return a


def choice(value, name: str, allowed) -> str:
    """One of ``allowed`` (strings), compared exactly."""
    allowed = list(allowed)
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {allowed}, got {value!r}")
    return value


def read_only(a: np.ndarray) -> np.ndarray:
    """``a`` itself if it is read-only, else a read-only view of it (no copy). numba compiles one
    specialisation per writeable flag of an array argument (a compile of seconds each), so the arrays
    a kernel only reads are passed with one flag whatever made them (a copy or a pickle of an env makes
    writable ones)."""
    if not a.flags.writeable:
        return a
    view = a.view()
    view.flags.writeable = False
    return view
