"""The equations of motion and the integrators' compiled kernels (MODEL.md, Chapters 3, 4, 8).

This module is the physics: one implementation, batched over a leading vehicle axis and compiled by
numba. A single vehicle is a batch of one. Layout of one vehicle's state row ``x`` (18 floats)::

    x[0:3] = b (inertial position)   x[3:12] = R (row-major)   x[12:15] = nu   x[15:18] = Omega

and of its input row ``u`` (9 floats): body force phi (0:3), body torque tau (3:6), and the inertial
velocity of the water (6:9; the quadratic drag acts on the velocity relative to it). ``p`` is the
packed :class:`~auv_gym.params.VehicleParams` row.

Explicit methods are *commutator-free Lie group Runge-Kutta* methods given as one table ``T`` of
shape (S+1, 1+n, S) (see :mod:`auv_gym.integrators`): stage ``i`` has the vector states
``y0 + h sum_j T[i, 0, j] k_j`` and the attitude
``R0 exp(h hat(sum_j T[i, 1, j] w_j)) ... exp(h hat(sum_j T[i, n, j] w_j))`` with ``w_j`` the stage
body rates (all-zero rows are skipped: exp(0) = I exactly); row ``S`` is the update.
Crouch-Grossman methods (one stage rate per exponential), the CFree RK4 of
Celledoni-Marthinsen-Owren and (with ``lie=False``, R advanced additively) classical RK4 are all
instances, so one kernel integrates them all. The same per-stage functions serve the fused loop
(inputs held over the step) and the stage-by-stage driver used for inputs that are functions of
time and state.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .params import P_B, P_DRAG, P_J, P_JINV, P_M, P_MINV, P_RCB, P_W
from .so3 import right_multiply_exp

STATE_SIZE = 18
INPUT_SIZE = 9

# Per-stage rates, one row per stage: vector rates (b', nu', Omega') in 0:9, the body rate w in 9:12
# and, for the additive (non-Lie) update, R' = R hat(Omega) row-major in 12:21.
RATES_SIZE = 21

# Kernel performance note: every array passed to a numba function costs an atomic reference-count
# pair, which dominated the step time when the stages took a dozen small work arrays. Hence rotations
# travel as nine scalars or in place inside the state rows, and each helper takes few arrays.

# --------------------------------------------------------------------------- small linear algebra


@njit(cache=True, error_model="numpy", inline="always")
def _matvec(p, off, x0, x1, x2):
    """(p[off:off+9] as a row-major 3x3) @ x."""
    return (
        p[off] * x0 + p[off + 1] * x1 + p[off + 2] * x2,
        p[off + 3] * x0 + p[off + 4] * x1 + p[off + 5] * x2,
        p[off + 6] * x0 + p[off + 7] * x1 + p[off + 8] * x2,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _matTvec(p, off, x0, x1, x2):
    """(p[off:off+9] as a row-major 3x3)^T @ x."""
    return (
        p[off] * x0 + p[off + 3] * x1 + p[off + 6] * x2,
        p[off + 1] * x0 + p[off + 4] * x1 + p[off + 7] * x2,
        p[off + 2] * x0 + p[off + 5] * x1 + p[off + 8] * x2,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# --------------------------------------------------------------------------- equations of motion


@njit(cache=True, error_model="numpy", inline="always")
def restoring_torque(x, p):
    """-r_CB x (B R^T e3) for the attitude in state row x: the buoyancy's righting moment."""
    B = p[P_B]  # R^T e3 is the third row of R: x[9:12]
    return _cross(p[P_RCB], p[P_RCB + 1], p[P_RCB + 2], -B * x[9], -B * x[10], -B * x[11])


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(x, u, p, attitude_only):
    """Body accelerations (nu', Omega') of MODEL.md's equations of motion at state row x.

    attitude_only selects the Chapter 4 plant: translation locked (nu' = 0) and no drag.
    """
    n0, n1, n2 = x[12], x[13], x[14]
    o0, o1, o2 = x[15], x[16], x[17]
    t0, t1, t2 = restoring_torque(x, p)
    j0, j1, j2 = _matvec(p, P_J, o0, o1, o2)
    g0, g1, g2 = _cross(j0, j1, j2, o0, o1, o2)
    t0 += g0 + u[3]
    t1 += g1 + u[4]
    t2 += g2 + u[5]
    if attitude_only:
        a0, a1, a2 = _matvec(p, P_JINV, t0, t1, t2)
        return 0.0, 0.0, 0.0, a0, a1, a2
    # Drag acts on the velocity relative to the water: nu - R^T v_current.
    c0, c1, c2 = _matTvec(x, 3, u[6], u[7], u[8])
    r0, r1, r2 = n0 - c0, n1 - c1, n2 - c2
    m0, m1, m2 = _matvec(p, P_M, n0, n1, n2)
    c0, c1, c2 = _cross(m0, m1, m2, o0, o1, o2)
    w_b = p[P_W] - p[P_B]
    f0 = c0 + p[P_DRAG] * abs(r0) * r0 + w_b * x[9] + u[0]
    f1 = c1 + p[P_DRAG + 1] * abs(r1) * r1 + w_b * x[10] + u[1]
    f2 = c2 + p[P_DRAG + 2] * abs(r2) * r2 + w_b * x[11] + u[2]
    c0, c1, c2 = _cross(m0, m1, m2, n0, n1, n2)
    t0 += c0 + p[P_DRAG + 3] * abs(o0) * o0
    t1 += c1 + p[P_DRAG + 4] * abs(o1) * o1
    t2 += c2 + p[P_DRAG + 5] * abs(o2) * o2
    a0, a1, a2 = _matvec(p, P_MINV, f0, f1, f2)
    b0, b1, b2 = _matvec(p, P_JINV, t0, t1, t2)
    return a0, a1, a2, b0, b1, b2


# --------------------------------------------------------------------------- commutator-free RK stages


@njit(cache=True, error_model="numpy", inline="always")
def _stage_state(i, x0, T, lie, h, K, out):
    """Write stage i's state (row S of the table: the update) into ``out`` (18 floats)."""
    S = K.shape[0]
    for q in range(STATE_SIZE):
        out[q] = x0[q]
    for j in range(i if i < S else S):  # vector states, and R for the additive update
        a = h * T[i, 0, j]
        if a != 0.0:
            for q in range(3):
                out[q] += a * K[j, q]
                out[12 + q] += a * K[j, 3 + q]
                out[15 + q] += a * K[j, 6 + q]
            if not lie:
                for q in range(9):
                    out[3 + q] += a * K[j, 12 + q]
    if lie:
        for e in range(1, T.shape[1]):
            v0 = 0.0
            v1 = 0.0
            v2 = 0.0
            for j in range(i if i < S else S):  # only rates already computed (K rows >= i are stale)
                a = T[i, e, j]
                v0 += a * K[j, 9]
                v1 += a * K[j, 10]
                v2 += a * K[j, 11]
            if v0 != 0.0 or v1 != 0.0 or v2 != 0.0:
                right_multiply_exp(out, 3, h * v0, h * v1, h * v2)


@njit(cache=True, error_model="numpy", inline="always")
def _stage_rates(i, xs, u, p, attitude_only, lie, K):
    """Evaluate the vector field at stage state ``xs`` and store stage i's rates in K[i]."""
    a0, a1, a2, b0, b1, b2 = accelerations(xs, u, p, attitude_only)
    o0, o1, o2 = xs[15], xs[16], xs[17]
    K[i, 0], K[i, 1], K[i, 2] = _matvec(xs, 3, xs[12], xs[13], xs[14])  # b' = R nu
    K[i, 3], K[i, 4], K[i, 5] = a0, a1, a2
    K[i, 6], K[i, 7], K[i, 8] = b0, b1, b2
    K[i, 9], K[i, 10], K[i, 11] = o0, o1, o2
    if not lie:  # R' = R hat(Omega)
        for r in range(3):
            q = 3 + 3 * r
            K[i, 12 + 3 * r] = xs[q + 1] * o2 - xs[q + 2] * o1
            K[i, 13 + 3 * r] = xs[q + 2] * o0 - xs[q] * o2
            K[i, 14 + 3 * r] = xs[q] * o1 - xs[q + 1] * o0


@njit(cache=True, error_model="numpy", inline="always")
def _row(P, i):
    """Per-vehicle row of a table that is either per-vehicle (N rows) or shared (1 row)."""
    return P[i] if P.shape[0] > 1 else P[0]


@njit(cache=True, error_model="numpy")
def all_finite(a):
    """True if every entry of the 2-D array ``a`` is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _load(src, i, dst):
    """dst[:] = src[i] (or src[0] for a shared one-row table), element-wise: no view is created."""
    r = i if src.shape[0] > 1 else 0
    for q in range(dst.shape[0]):
        dst[q] = src[r, q]


# The fused loops copy each vehicle's rows into arrays private to the thread's chunk: views of the
# shared batch arrays would update one shared reference count from both cores on every call.


@njit(cache=True, error_model="numpy", inline="always")
def _load_input(force, torque, current, i, u):
    """u = (force, torque, current) of vehicle i; force and torque may be shared (one row)."""
    _load(force, i, u[0:3])
    _load(torque, i, u[3:6])
    _load(current, i, u[6:9])


def _cf_advance(X, force, torque, current, P, T, lie, h, n_steps, attitude_only):
    """Advance every vehicle ``n_steps`` steps of size h with force, torque (N or 1, 3) held and the
    water at velocity ``current``. Returns False (and changes nothing) if an input is not finite."""
    if not (all_finite(force) and all_finite(torque)):
        return False
    N = X.shape[0]
    S = T.shape[2]
    n_chunks = min(N, 64)
    for c in prange(n_chunks):
        K = np.zeros((S, RATES_SIZE))
        xs = np.empty(STATE_SIZE)
        x = np.empty(STATE_SIZE)
        u = np.empty(INPUT_SIZE)
        p = np.empty(P.shape[1])
        table = T.copy()
        for i in range(c * N // n_chunks, (c + 1) * N // n_chunks):
            _load(X, i, x)
            _load_input(force, torque, current, i, u)
            _load(P, i, p)
            for _ in range(n_steps):
                for s in range(S):
                    _stage_state(s, x, table, lie, h, K, xs)
                    _stage_rates(s, xs, u, p, attitude_only, lie, K)
                _stage_state(S, x, table, lie, h, K, xs)
                for q in range(STATE_SIZE):
                    x[q] = xs[q]
            for q in range(STATE_SIZE):
                X[i, q] = x[q]
    return True


cf_advance_serial = njit(cache=True, error_model="numpy")(_cf_advance)
cf_advance_parallel = njit(cache=True, error_model="numpy", parallel=True)(_cf_advance)


@njit(cache=True, error_model="numpy")
def cf_stage_state(i, X, Xs, T, lie, h, K):
    """Batched :func:`_stage_state`: stage i's state of every vehicle into Xs (N, 18)."""
    for n in range(X.shape[0]):
        _stage_state(i, X[n], T, lie, h, K[n], Xs[n])


@njit(cache=True, error_model="numpy")
def cf_stage_rates(i, Xs, U, P, attitude_only, lie, K):
    """Batched :func:`_stage_rates` (K: (N, S, 21)). Returns False if an input is not finite."""
    if not all_finite(U):
        return False
    for n in range(Xs.shape[0]):
        _stage_rates(i, Xs[n], _row(U, n), _row(P, n), attitude_only, lie, K[n])
    return True


# ----------------------------------------------------------------- LGVI


@njit(cache=True, error_model="numpy", inline="always")
def _cayley_solve(g0, g1, g2, f0, f1, f2, p):
    """Newton on G(f) = g + g x f + (g.f) f - 2 J f = 0; returns the Cayley vector f."""
    for _ in range(30):
        gf = g0 * f0 + g1 * f1 + g2 * f2
        c0, c1, c2 = _cross(g0, g1, g2, f0, f1, f2)
        j0, j1, j2 = _matvec(p, P_J, f0, f1, f2)
        G0 = g0 + c0 + gf * f0 - 2.0 * j0
        G1 = g1 + c1 + gf * f1 - 2.0 * j1
        G2 = g2 + c2 + gf * f2 - 2.0 * j2
        # dG/df = hat(g) + (g.f) I + f g^T - 2 J, solved by Cramer's rule (close to -2J: well posed)
        a00 = gf + f0 * g0 - 2.0 * p[P_J]
        a01 = -g2 + f0 * g1 - 2.0 * p[P_J + 1]
        a02 = g1 + f0 * g2 - 2.0 * p[P_J + 2]
        a10 = g2 + f1 * g0 - 2.0 * p[P_J + 3]
        a11 = gf + f1 * g1 - 2.0 * p[P_J + 4]
        a12 = -g0 + f1 * g2 - 2.0 * p[P_J + 5]
        a20 = -g1 + f2 * g0 - 2.0 * p[P_J + 6]
        a21 = g0 + f2 * g1 - 2.0 * p[P_J + 7]
        a22 = gf + f2 * g2 - 2.0 * p[P_J + 8]
        c00 = a11 * a22 - a12 * a21
        c01 = a12 * a20 - a10 * a22
        c02 = a10 * a21 - a11 * a20
        inv_det = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
        d0 = (G0 * c00 + G1 * (a02 * a21 - a01 * a22) + G2 * (a01 * a12 - a02 * a11)) * inv_det
        d1 = (G0 * c01 + G1 * (a00 * a22 - a02 * a20) + G2 * (a02 * a10 - a00 * a12)) * inv_det
        d2 = (G0 * c02 + G1 * (a01 * a20 - a00 * a21) + G2 * (a00 * a11 - a01 * a10)) * inv_det
        f0 -= d0
        f1 -= d1
        f2 -= d2
        # Quadratic convergence: once the update is 1e-13 of f, f is exact to round-off.
        if abs(d0) + abs(d1) + abs(d2) <= 1e-13 * (abs(f0) + abs(f1) + abs(f2)):
            break
    return f0, f1, f2


@njit(cache=True, error_model="numpy", inline="always")
def _cayley_entries(f0, f1, f2):
    """Entries (row-major) of F = I + 2/(1+|f|^2) (hat f + hat f^2)."""
    ff = f0 * f0 + f1 * f1 + f2 * f2
    s = 2.0 / (1.0 + ff)
    return (
        1.0 + s * (f0 * f0 - ff),
        s * (f0 * f1 - f2),
        s * (f0 * f2 + f1),
        s * (f1 * f0 + f2),
        1.0 + s * (f1 * f1 - ff),
        s * (f1 * f2 - f0),
        s * (f2 * f0 - f1),
        s * (f2 * f1 + f0),
        1.0 + s * (f2 * f2 - ff),
    )


@njit(cache=True, error_model="numpy", inline="always")
def _lgvi_begin(x, u, p, h, thesis, x_new, F):
    """Solve for F (into F, 9 entries), write R_{k+1} = R_k F into x_new and a predicted
    Omega_{k+1}, used only to evaluate a state-dependent torque at k+1 (Omega_k for the thesis'
    scheme, as in its (8.11); J^-1 F^T (Pi_k + h tau_k), accurate to O(h^2), for ``lgvi``)."""
    o0, o1, o2 = x[15], x[16], x[17]
    P0, P1, P2 = _matvec(p, P_J, o0, o1, o2)
    m0, m1, m2 = restoring_torque(x, p)
    if thesis:  # (8.9): no forcing inside the implicit equation
        g0, g1, g2 = h * P0, h * P1, h * P2
    else:  # g = h Pi_k + h^2/2 tau_k
        g0 = h * P0 + 0.5 * h * h * (u[3] + m0)
        g1 = h * P1 + 0.5 * h * h * (u[4] + m1)
        g2 = h * P2 + 0.5 * h * h * (u[5] + m2)
    f0, f1, f2 = _cayley_solve(g0, g1, g2, 0.5 * h * o0, 0.5 * h * o1, 0.5 * h * o2, p)
    e = _cayley_entries(f0, f1, f2)
    for q in range(9):
        F[q] = e[q]
    for q in range(STATE_SIZE):
        x_new[q] = x[q]
    for r in range(3):  # R_{k+1} = R_k F
        for c in range(3):
            x_new[3 + 3 * r + c] = x[3 + 3 * r] * F[c] + x[4 + 3 * r] * F[3 + c] + x[5 + 3 * r] * F[6 + c]
    if not thesis:
        q0, q1, q2 = _matTvec(F, 0, P0 + h * (u[3] + m0), P1 + h * (u[4] + m1), P2 + h * (u[5] + m2))
        x_new[15], x_new[16], x_new[17] = _matvec(p, P_JINV, q0, q1, q2)


@njit(cache=True, error_model="numpy", inline="always")
def _lgvi_end(x, x_new, u, u_next, p, h, thesis, F):
    """Complete the step: Omega_{k+1} from the discrete momentum update, into x_new."""
    P0, P1, P2 = _matvec(p, P_J, x[15], x[16], x[17])
    m0, m1, m2 = restoring_torque(x, p)
    if thesis:  # (8.11): J W1 = F^T J W0 + h M_b(R_k) + h/2 (tau^- + tau^+)
        q0, q1, q2 = _matTvec(F, 0, P0, P1, P2)
        q0 += h * m0 + 0.5 * h * (u[3] + u_next[3])
        q1 += h * m1 + 0.5 * h * (u[4] + u_next[4])
        q2 += h * m2 + 0.5 * h * (u[5] + u_next[5])
    else:  # Pi_{k+1} = F^T (Pi_k + h/2 tau_k) + h/2 tau_{k+1}
        q0, q1, q2 = _matTvec(F, 0, P0 + 0.5 * h * (u[3] + m0), P1 + 0.5 * h * (u[4] + m1), P2 + 0.5 * h * (u[5] + m2))
        n0, n1, n2 = restoring_torque(x_new, p)
        q0 += 0.5 * h * (u_next[3] + n0)
        q1 += 0.5 * h * (u_next[4] + n1)
        q2 += 0.5 * h * (u_next[5] + n2)
    x_new[15], x_new[16], x_new[17] = _matvec(p, P_JINV, q0, q1, q2)


def _lgvi_advance(X, force, torque, current, P, h, n_steps, thesis):
    """Fused LGVI steps with the inputs held (tau^- = tau^+). Returns False on non-finite input."""
    if not (all_finite(force) and all_finite(torque)):
        return False
    N = X.shape[0]
    n_chunks = min(N, 64)
    for c in prange(n_chunks):
        F = np.empty(9)
        x_new = np.empty(STATE_SIZE)
        x = np.empty(STATE_SIZE)
        u = np.empty(INPUT_SIZE)
        p = np.empty(P.shape[1])
        for i in range(c * N // n_chunks, (c + 1) * N // n_chunks):
            _load(X, i, x)
            _load_input(force, torque, current, i, u)
            _load(P, i, p)
            for _ in range(n_steps):
                _lgvi_begin(x, u, p, h, thesis, x_new, F)
                _lgvi_end(x, x_new, u, u, p, h, thesis, F)
                for q in range(STATE_SIZE):
                    x[q] = x_new[q]
            for q in range(STATE_SIZE):
                X[i, q] = x[q]
    return True


lgvi_advance_serial = njit(cache=True, error_model="numpy")(_lgvi_advance)
lgvi_advance_parallel = njit(cache=True, error_model="numpy", parallel=True)(_lgvi_advance)


@njit(cache=True, error_model="numpy")
def lgvi_begin(X, U, P, h, thesis, X_new, Fs):
    """Batched :func:`_lgvi_begin` (Fs: (N, 9) output). Returns False on non-finite input."""
    if not all_finite(U):
        return False
    for n in range(X.shape[0]):
        _lgvi_begin(X[n], _row(U, n), _row(P, n), h, thesis, X_new[n], Fs[n])
    return True


@njit(cache=True, error_model="numpy")
def lgvi_end(X, X_new, U, U_next, P, h, thesis, Fs):
    """Batched :func:`_lgvi_end`. Returns False on non-finite input."""
    if not all_finite(U_next):
        return False
    for n in range(X.shape[0]):
        _lgvi_end(X[n], X_new[n], _row(U, n), _row(U_next, n), _row(P, n), h, thesis, Fs[n])
    return True
