"""SO(3) helpers: hat, vee, exp, log and projection onto SO(3).

The scalar kernels (``exp_coefficients``, ``exp_entries``, ``right_multiply_exp``, ``log3``) are
compiled with numba and are the single implementation used by the integrators (the vectorised kernel
applies them lane by lane: ``right_multiply_exp_lanes``); the public functions below wrap them for
arrays of any leading shape ``(..., 3)`` or ``(..., 3, 3)``.

Robust branches (see docs/model.md): ``exp`` switches to its Taylor series for small angles, where
``sin(t)/t`` loses digits (below 0.05 rad, where a series to t^8 is exact to round-off, see
exp_series); ``log`` reads the angle with ``atan2`` (never ``arccos``, which is ill-conditioned
near 0 and pi) and, beyond 120 degrees, reads the axis from the symmetric part
``(R + R^T)/2 - cos(t) I = (1 - cos t) n n^T``, which stays accurate up to and including pi.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_SMALL_ANGLE = 1e-4
SERIES_ANGLE2 = 0.05**2  # |w|^2 below which exp uses its series


@njit(cache=True, error_model="numpy", inline="always")
def exp_series(t2):
    """Coefficients (A, B) of exp(hat(w)) = I + A hat(w) + B hat(w)^2 by their Taylor series in
    t2 = |w|^2, for |w| < 0.05: the series of A = sin(t)/t and B = (1 - cos t)/t^2 to t^8 leaves a
    truncation error below t^10/11! < 3e-21 there, far under round-off. Branch-free and without
    sin/cos, so that it vectorises: the integrators' hottest call (h |Omega| < 0.05 is the rule)."""
    a = 1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0)))
    b = 0.5 * (1.0 - t2 / 12.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))))
    return a, b


@njit(cache=True, error_model="numpy", inline="always")
def exp_coefficients(t2):
    """Coefficients (A, B) of exp(hat(w)) for t2 = |w|^2: :func:`exp_series` below 0.05 rad, else
    Rodrigues' sin(t)/t and 2 sin^2(t/2)/t^2 (one half-angle sin/cos pair)."""
    if t2 < SERIES_ANGLE2:
        return exp_series(t2)
    t = math.sqrt(t2)
    s = math.sin(0.5 * t)
    return 2.0 * s * math.cos(0.5 * t) / t, 2.0 * s * s / t2


@njit(cache=True, error_model="numpy", inline="always")
def exp_entries_from(w0, w1, w2, t2, a, b):
    """The nine entries (row-major) of I + a hat(w) + b hat(w)^2, t2 = |w|^2 (hat(w)^2 = w w^T - t2 I)."""
    return (
        1.0 + b * (w0 * w0 - t2),
        -a * w2 + b * w0 * w1,
        a * w1 + b * w0 * w2,
        a * w2 + b * w0 * w1,
        1.0 + b * (w1 * w1 - t2),
        -a * w0 + b * w1 * w2,
        -a * w1 + b * w0 * w2,
        a * w0 + b * w1 * w2,
        1.0 + b * (w2 * w2 - t2),
    )


@njit(cache=True, error_model="numpy", inline="always")
def exp_entries(w0, w1, w2):
    """The nine entries (row-major) of exp(hat(w)) (Rodrigues; Taylor series below 0.05 rad)."""
    t2 = w0 * w0 + w1 * w1 + w2 * w2
    a, b = exp_coefficients(t2)
    return exp_entries_from(w0, w1, w2, t2, a, b)


@njit(cache=True, error_model="numpy", inline="always")
def right_multiply_exp(M, off, w0, w1, w2):
    """In place: the row-major 3x3 block M[off:off+9] becomes M exp(hat(w))."""
    e = exp_entries(w0, w1, w2)
    for r in range(3):
        m0, m1, m2 = M[off + 3 * r], M[off + 3 * r + 1], M[off + 3 * r + 2]
        M[off + 3 * r] = m0 * e[0] + m1 * e[3] + m2 * e[6]
        M[off + 3 * r + 1] = m0 * e[1] + m1 * e[4] + m2 * e[7]
        M[off + 3 * r + 2] = m0 * e[2] + m1 * e[5] + m2 * e[8]


@njit(cache=True, error_model="numpy", inline="always")
def right_multiply_exp_lanes(M, off, w, n):
    """Lanes 0..n-1 of a structure-of-arrays block, in place: the rotation in rows off..off+8 of
    M (row-major entries, one column per lane) becomes M exp(hat(w)); ``w`` (6, lanes) holds the
    rotation vectors in rows 0:3, rows 3:6 are scratch.

    The loops over lanes vectorise: the coefficients come from the branch-free series for every
    lane, and only lanes past its range (rare: h |Omega| >= 0.05) are redone with sin/cos in a scalar
    pass. Each lane gets exactly :func:`right_multiply_exp`'s result.
    """
    large = False
    for l in range(n):
        t2 = w[0, l] * w[0, l] + w[1, l] * w[1, l] + w[2, l] * w[2, l]
        w[3, l], w[4, l] = exp_series(t2)
        w[5, l] = t2
        large |= t2 >= SERIES_ANGLE2
    if large:
        for l in range(n):
            if w[5, l] >= SERIES_ANGLE2:
                w[3, l], w[4, l] = exp_coefficients(w[5, l])
    for l in range(n):
        e = exp_entries_from(w[0, l], w[1, l], w[2, l], w[5, l], w[3, l], w[4, l])
        for r in range(3):
            q = off + 3 * r
            m0, m1, m2 = M[q, l], M[q + 1, l], M[q + 2, l]
            M[q, l] = m0 * e[0] + m1 * e[3] + m2 * e[6]
            M[q + 1, l] = m0 * e[1] + m1 * e[4] + m2 * e[7]
            M[q + 2, l] = m0 * e[2] + m1 * e[5] + m2 * e[8]


@njit(cache=True, error_model="numpy")
def log3(R, out):
    """Write log(R) (the rotation vector, angle in [0, pi]) into the 3-vector ``out``."""
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    v0 = 0.5 * (R[2, 1] - R[1, 2])
    v1 = 0.5 * (R[0, 2] - R[2, 0])
    v2 = 0.5 * (R[1, 0] - R[0, 1])
    s = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    t = math.atan2(s, c)
    if c > -0.5:
        # v = sin(t) n: scale by t / sin(t), Taylor series for tiny angles.
        if t < _SMALL_ANGLE:
            k = 1.0 + t * t / 6.0
        else:
            k = t / s
        out[0] = k * v0
        out[1] = k * v1
        out[2] = k * v2
        return
    # Beyond 120 deg: axis from the symmetric part, column with the largest diagonal.
    d0 = R[0, 0] - c
    d1 = R[1, 1] - c
    d2 = R[2, 2] - c
    i = 0
    if d1 > d0 and d1 >= d2:
        i = 1
    elif d2 > d0 and d2 > d1:
        i = 2
    n0 = 0.5 * (R[0, i] + R[i, 0])
    n1 = 0.5 * (R[1, i] + R[i, 1])
    n2 = 0.5 * (R[2, i] + R[i, 2])
    if i == 0:
        n0 = d0
    elif i == 1:
        n1 = d1
    else:
        n2 = d2
    norm = math.sqrt(n0 * n0 + n1 * n1 + n2 * n2)
    if n0 * v0 + n1 * v1 + n2 * v2 < 0.0:  # orient the axis along sin(t) n
        norm = -norm
    out[0] = t * n0 / norm
    out[1] = t * n1 / norm
    out[2] = t * n2 / norm


@njit(cache=True, error_model="numpy")
def _exp_batch(w, out):
    for i in range(w.shape[0]):
        e = exp_entries(w[i, 0], w[i, 1], w[i, 2])
        for q in range(9):
            out[i, q] = e[q]


@njit(cache=True, error_model="numpy")
def _log_batch(R, out):
    for i in range(R.shape[0]):
        log3(R[i], out[i])


def _as_vectors(w, name):
    w = np.asarray(w, dtype=np.float64)
    if w.ndim < 1 or w.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (..., 3), got {w.shape}")
    return w


def _as_matrices(R, name):
    R = np.asarray(R, dtype=np.float64)
    if R.ndim < 2 or R.shape[-2:] != (3, 3):
        raise ValueError(f"{name} must have shape (..., 3, 3), got {R.shape}")
    return R


def hat(w) -> np.ndarray:
    """Skew matrix of ``w`` (shape (..., 3)): ``hat(w) @ z == cross(w, z)``."""
    w = _as_vectors(w, "w")
    out = np.zeros(w.shape + (3,))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def cross(a, b) -> np.ndarray:
    """Cross product over the last axis, broadcasting (several times faster than np.cross on small
    batches, which matters in per-step control laws)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def vee(A) -> np.ndarray:
    """Inverse of :func:`hat` applied to the skew part of ``A`` (shape (..., 3, 3))."""
    A = _as_matrices(A, "A")
    return 0.5 * np.stack(
        [A[..., 2, 1] - A[..., 1, 2], A[..., 0, 2] - A[..., 2, 0], A[..., 1, 0] - A[..., 0, 1]], axis=-1
    )


def exp(w) -> np.ndarray:
    """Rotation matrices exp(hat(w)) for rotation vectors ``w`` of shape (..., 3)."""
    w = _as_vectors(w, "w")
    flat = np.ascontiguousarray(w.reshape(-1, 3))
    out = np.empty((flat.shape[0], 9))
    _exp_batch(flat, out)
    return out.reshape(w.shape + (3,))


def log(R) -> np.ndarray:
    """Rotation vectors (angle in [0, pi]) of rotation matrices ``R`` of shape (..., 3, 3)."""
    R = _as_matrices(R, "R")
    flat = np.ascontiguousarray(R.reshape(-1, 3, 3))
    out = np.empty((flat.shape[0], 3))
    _log_batch(flat, out)
    return out.reshape(R.shape[:-1])


def angle(R) -> np.ndarray:
    """Rotation angle |log R| in radians, in [0, pi]."""
    return np.linalg.norm(log(R), axis=-1)


def project(A) -> np.ndarray:
    """Nearest rotation matrix (Frobenius norm) to each ``A`` of shape (..., 3, 3), by SVD."""
    A = _as_matrices(A, "A")
    if not np.all(np.isfinite(A)):
        raise ValueError("A must be finite to be projected onto SO(3)")
    U, _, Vt = np.linalg.svd(A)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    U = U.copy()
    U[..., :, 2] *= d[..., None]
    return U @ Vt


def orthogonality_error(R) -> np.ndarray:
    """Frobenius norm of R^T R - I for each R of shape (..., 3, 3)."""
    R = _as_matrices(R, "R")
    return np.linalg.norm(np.swapaxes(R, -1, -2) @ R - np.eye(3), axis=(-2, -1))


def euler_123(R) -> np.ndarray:
    """Euler angles (phi, theta, psi) of the thesis' convention R = Rz(psi) Ry(theta) Rx(phi).

    For plotting only: never integrate these.
    """
    R = _as_matrices(R, "R")
    theta = -np.arcsin(np.clip(R[..., 2, 0], -1.0, 1.0))
    phi = np.arctan2(R[..., 2, 1], R[..., 2, 2])
    psi = np.arctan2(R[..., 1, 0], R[..., 0, 0])
    return np.stack([phi, theta, psi], axis=-1)


def from_euler_123(angles) -> np.ndarray:
    """R = Rz(psi) Ry(theta) Rx(phi) for ``angles`` = (phi, theta, psi) of shape (..., 3)."""
    a = _as_vectors(angles, "angles")
    cf, sf = np.cos(a[..., 0]), np.sin(a[..., 0])
    ct, st = np.cos(a[..., 1]), np.sin(a[..., 1])
    cp, sp = np.cos(a[..., 2]), np.sin(a[..., 2])
    R = np.empty(a.shape + (3,))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = -st, ct * sf, ct * cf
    return R
