"""The equations of motion and the integrators' compiled kernels (docs/model.md; the thesis' Chapters 3, 4, 8).

This module is the physics: one implementation, batched over vehicles and compiled by numba. The
kernels work on *blocks* of vehicles in structure-of-arrays form: a 2-D array with one row per
component and one column (lane) per vehicle, so that the innermost loops run over lanes and LLVM
vectorises them across vehicles (SIMD). The equations themselves are scalar functions of one lane,
``accelerations(x, u, p, l, ...)``, called in those loops: the same code serves one vehicle (a block
of one lane) and thousands. Rows of a block:

    x (STATE_SIZE = 18): 0:3 b (inertial position), 3:12 R (row-major), 12:15 nu, 15:18 Omega
    u (INPUT_SIZE = 9):  0:3 body force phi, 3:6 body torque tau, 6:9 inertial velocity of the water
    p (P_SIZE):          the packed VehicleParams (auv_gym.params)

The Simulator keeps its state as rows (N, 18); the kernels copy each block in and out.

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

Performance notes. Arrays are not passed per lane (a numba view costs an atomic reference-count
pair, which would also stop vectorisation): per-lane code reads ``a[row, l]``. No FMA contraction
or reassociation is allowed (no fastmath), so a lane computes bit for bit what a lone vehicle does,
whatever the vector width. The one branch of the hot path, the SO(3) exponential's switch between
its series and sin/cos, is taken out of the vector loops (:func:`auv_gym.so3.right_multiply_exp_lanes`).
"""

from __future__ import annotations

import functools
import math

import numpy as np
from numba import njit, prange

from .params import P_B, P_DRAG, P_J, P_JINV, P_LDRAG, P_M, P_MINV, P_RCB, P_W
from .so3 import right_multiply_exp_lanes

STATE_SIZE = 18
INPUT_SIZE = 9

# Per-stage rates, one row per stage: vector rates (b', nu', Omega') in 0:9, the body rate w in 9:12
# and, for the additive (non-Lie) update, R' = R hat(Omega) row-major in 12:21.
RATES_SIZE = 21

LANES = 16
"""Vehicles per block of the vectorised kernel. A compile-time constant, so that block strides are
known to LLVM. Measured at N = 4096 (rkcg4, CPU time of one thread, machine shared): 8 lanes 11-12,
16 lanes 12.4-12.9, 32 lanes 8.4-11.5, 64 lanes 7.3-9.8 M vehicle-steps/s: 16 lanes (four 256-bit
vectors) keep a block's rkcg4 work arrays at ~11 kB, well inside the L1 cache."""

# --------------------------------------------------------------------------- small linear algebra


@njit(cache=True, error_model="numpy", inline="always")
def _matvec(A, off, l, x0, x1, x2):
    """(rows off..off+8 of lane l of A, a row-major 3x3) @ x."""
    return (
        A[off, l] * x0 + A[off + 1, l] * x1 + A[off + 2, l] * x2,
        A[off + 3, l] * x0 + A[off + 4, l] * x1 + A[off + 5, l] * x2,
        A[off + 6, l] * x0 + A[off + 7, l] * x1 + A[off + 8, l] * x2,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _matTvec(A, off, l, x0, x1, x2):
    """(rows off..off+8 of lane l of A, a row-major 3x3)^T @ x."""
    return (
        A[off, l] * x0 + A[off + 3, l] * x1 + A[off + 6, l] * x2,
        A[off + 1, l] * x0 + A[off + 4, l] * x1 + A[off + 7, l] * x2,
        A[off + 2, l] * x0 + A[off + 5, l] * x1 + A[off + 8, l] * x2,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


# --------------------------------------------------------------------------- equations of motion


@njit(cache=True, error_model="numpy", inline="always")
def restoring_torque(x, p, l):
    """-r_CB x (B R^T e3) for the attitude of lane l of x: the buoyancy's righting moment."""
    B = p[P_B, l]  # R^T e3 is the third row of R: x[9:12]
    return _cross(p[P_RCB, l], p[P_RCB + 1, l], p[P_RCB + 2, l], -B * x[9, l], -B * x[10, l], -B * x[11, l])


@njit(cache=True, error_model="numpy", inline="always")
def accelerations(x, u, p, l, attitude_only):
    """Body accelerations (nu', Omega') of lane l: the equations of motion of docs/model.md, Section 3.

    Hydrodynamics act on the velocity relative to the water, nu_r = nu - R^T v_c (v_c: the water's
    inertial velocity, u[6:9], taken constant over a step), the rigid-body terms on nu. For a body
    frame at the centre of gravity and a current constant in the inertial frame, the rigid-body
    terms in nu equal the same terms in nu_r, so the whole equation reads (Fossen 2011, Sec. 10.3;
    docs/model.md, Section 3.3)

        M nu_r'  = (M nu_r) x Omega + D_nu(nu_r) nu_r + (W - B) R^T e3 + phi
        J Omega' = (J Omega) x Omega + (M nu_r) x nu_r + D_Omega(Omega) Omega - r_CB x (B R^T e3) + tau
        nu'      = nu_r' + (R^T v_c) x Omega       (the water's velocity seen from the turning body)

    with the drag D_nu(nu_r) = diag(D_i |nu_r,i| + L_i), D_Omega likewise (quadratic D and linear L
    coefficients, both <= 0; with L = 0, ODIN's case, D |r| + 0 = D |r| exactly: its drag as before)
    and M = m I + M_A, J = J_b + J_A. Derivation: M_RB nu' + M_A nu_r' = (m nu) x Omega
    + (M_A nu_r) x Omega + ..., and nu_r' = nu' - (R^T v_c)' = nu' + Omega x (R^T v_c); substituting
    nu = nu_r + R^T v_c, m (Omega x nu) + m nu' = m (Omega x nu_r) + m nu_r'. The Munk moment
    (M nu_r) x nu_r is added mass only ((m nu_r) x nu_r = 0). So a vehicle at rest in the water
    (nu_r = 0, Omega = 0, W = B, r_CB = 0) feels no force or torque, whatever M_A. For zero current
    R^T v_c = 0 exactly and every operation is the one of the still-water model: bit-identical.

    attitude_only selects the Chapter 4 plant: translation locked (nu' = 0), no drag, no current.
    """
    o0, o1, o2 = x[15, l], x[16, l], x[17, l]
    t0, t1, t2 = restoring_torque(x, p, l)
    j0, j1, j2 = _matvec(p, P_J, l, o0, o1, o2)
    g0, g1, g2 = _cross(j0, j1, j2, o0, o1, o2)
    t0 += g0 + u[3, l]
    t1 += g1 + u[4, l]
    t2 += g2 + u[5, l]
    if attitude_only:
        a0, a1, a2 = _matvec(p, P_JINV, l, t0, t1, t2)
        return 0.0, 0.0, 0.0, a0, a1, a2
    c0, c1, c2 = _matTvec(x, 3, l, u[6, l], u[7, l], u[8, l])  # R^T v_c: the water in body axes
    r0, r1, r2 = x[12, l] - c0, x[13, l] - c1, x[14, l] - c2  # nu_r
    m0, m1, m2 = _matvec(p, P_M, l, r0, r1, r2)
    k0, k1, k2 = _cross(m0, m1, m2, o0, o1, o2)
    w_b = p[P_W, l] - p[P_B, l]
    f0 = k0 + (p[P_DRAG, l] * abs(r0) + p[P_LDRAG, l]) * r0 + w_b * x[9, l] + u[0, l]
    f1 = k1 + (p[P_DRAG + 1, l] * abs(r1) + p[P_LDRAG + 1, l]) * r1 + w_b * x[10, l] + u[1, l]
    f2 = k2 + (p[P_DRAG + 2, l] * abs(r2) + p[P_LDRAG + 2, l]) * r2 + w_b * x[11, l] + u[2, l]
    k0, k1, k2 = _cross(m0, m1, m2, r0, r1, r2)
    t0 += k0 + (p[P_DRAG + 3, l] * abs(o0) + p[P_LDRAG + 3, l]) * o0
    t1 += k1 + (p[P_DRAG + 4, l] * abs(o1) + p[P_LDRAG + 4, l]) * o1
    t2 += k2 + (p[P_DRAG + 5, l] * abs(o2) + p[P_LDRAG + 5, l]) * o2
    a0, a1, a2 = _matvec(p, P_MINV, l, f0, f1, f2)
    e0, e1, e2 = _cross(c0, c1, c2, o0, o1, o2)
    b0, b1, b2 = _matvec(p, P_JINV, l, t0, t1, t2)
    return a0 + e0, a1 + e1, a2 + e2, b0, b1, b2


# --------------------------------------------------------------------------- commutator-free RK stages


@njit(cache=True, error_model="numpy", inline="always")
def _stage_state(i, x0, T, lie, h, K, xs, w, n):
    """Stage i's state (row S of the table: the update) of lanes 0..n-1 into ``xs``.

    x0, xs: (18, lanes); K: (S, 21, lanes) stage rates; w: (6, lanes) scratch. Only rates already
    computed are read (K rows >= i are stale)."""
    S = K.shape[0]
    m = min(i, S)
    for l in range(n):
        for q in range(STATE_SIZE):
            xs[q, l] = x0[q, l]
    for j in range(m):  # vector states, and R for the additive update
        a = h * T[i, 0, j]
        if a != 0.0:
            for l in range(n):
                for q in range(3):
                    xs[q, l] += a * K[j, q, l]
                    xs[12 + q, l] += a * K[j, 3 + q, l]
                    xs[15 + q, l] += a * K[j, 6 + q, l]
            if not lie:
                for l in range(n):
                    for q in range(9):
                        xs[3 + q, l] += a * K[j, 12 + q, l]
    if lie:
        for e in range(1, T.shape[1]):
            used = False
            for j in range(m):
                used |= T[i, e, j] != 0.0
            if not used:
                continue
            for l in range(n):
                w[0, l] = 0.0
                w[1, l] = 0.0
                w[2, l] = 0.0
            for j in range(m):
                a = T[i, e, j]
                for l in range(n):
                    w[0, l] += a * K[j, 9, l]
                    w[1, l] += a * K[j, 10, l]
                    w[2, l] += a * K[j, 11, l]
            for l in range(n):
                w[0, l] *= h
                w[1, l] *= h
                w[2, l] *= h
            right_multiply_exp_lanes(xs, 3, w, n)


@njit(cache=True, error_model="numpy", inline="always")
def _lane_rates(i, xs, u, p, l, attitude_only, K):
    """Stage i's rates of lane l into K[i, 0:12, l]: b' = R nu, nu', Omega' and the body rate."""
    a0, a1, a2, b0, b1, b2 = accelerations(xs, u, p, l, attitude_only)
    K[i, 0, l], K[i, 1, l], K[i, 2, l] = _matvec(xs, 3, l, xs[12, l], xs[13, l], xs[14, l])
    K[i, 3, l], K[i, 4, l], K[i, 5, l] = a0, a1, a2
    K[i, 6, l], K[i, 7, l], K[i, 8, l] = b0, b1, b2
    K[i, 9, l], K[i, 10, l], K[i, 11, l] = xs[15, l], xs[16, l], xs[17, l]


@njit(cache=True, error_model="numpy", inline="always")
def _stage_rates(i, xs, u, p, attitude_only, lie, K, n):
    """Evaluate the vector field at the stage states ``xs`` of lanes 0..n-1 into K[i]."""
    if attitude_only:  # one loop per plant: the flag is then a constant inside the vector loop
        for l in range(n):
            _lane_rates(i, xs, u, p, l, True, K)
    else:
        for l in range(n):
            _lane_rates(i, xs, u, p, l, False, K)
    if not lie:  # R' = R hat(Omega)
        for l in range(n):
            o0, o1, o2 = xs[15, l], xs[16, l], xs[17, l]
            for r in range(3):
                q = 3 + 3 * r
                K[i, 12 + 3 * r, l] = xs[q + 1, l] * o2 - xs[q + 2, l] * o1
                K[i, 13 + 3 * r, l] = xs[q + 2, l] * o0 - xs[q, l] * o2
                K[i, 14 + 3 * r, l] = xs[q, l] * o1 - xs[q + 1, l] * o0


# --------------------------------------------------------------------------- blocks in and out


@njit(cache=True, error_model="numpy")
def all_finite(a):
    """True if every entry of the 2-D array ``a`` is finite."""
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[i, j]):
                return False
    return True


INPUT_LIMIT = 1e4
"""The largest body force (N) or torque (Nm) per axis the model accepts (see auv_gym.simulator)."""


@njit(cache=True, error_model="numpy")
def all_within_input_limit(a):
    """True if every entry of the 2-D array ``a`` is finite and at most INPUT_LIMIT in magnitude (one
    comparison each: NaN fails it)."""
    outside = 0  # a count, not an early return: the loop then vectorises
    for i in range(a.shape[0]):
        for j in range(a.shape[1]):
            outside += not (abs(a[i, j]) <= INPUT_LIMIT)
    return outside == 0


@njit(cache=True, error_model="numpy", inline="always")
def _gather(src, lo, n, dst, row, cols):
    """dst[row:row+cols, 0:n] = src[lo:lo+n].T: vehicles lo..lo+n-1 into lanes. ``cols`` (src's columns)
    is passed as a constant, so that the inlined copy has a fixed inner trip count (unrolled): this copy
    is paid at every call, i.e. every step of a one-step call (docs/performance.md, "per-call cost")."""
    for l in range(n):
        for q in range(cols):
            dst[row + q, l] = src[lo + l, q]


@njit(cache=True, error_model="numpy", inline="always")
def _gather_table(src, lo, n, dst, row, cols):
    """:func:`_gather` for a table that may have one row shared by all vehicles (force, torque,
    params): that one is copied into every lane once per chunk by :func:`_broadcast` instead."""
    if src.shape[0] > 1:
        _gather(src, lo, n, dst, row, cols)


@njit(cache=True, error_model="numpy", inline="always")
def _broadcast(src, dst, row, n):
    """A one-row table into lanes 0..n-1 of dst's rows row.. (see :func:`_gather_table`)."""
    if src.shape[0] == 1:
        for l in range(n):
            for q in range(src.shape[1]):
                dst[row + q, l] = src[0, q]


@njit(cache=True, error_model="numpy", inline="always")
def _scatter(src, lo, n, dst, cols):
    """dst[lo:lo+n, 0:cols] = src[0:cols, 0:n].T: lanes back into vehicle rows (``cols`` as in :func:`_gather`)."""
    for l in range(n):
        for q in range(cols):
            dst[lo + l, q] = src[q, l]


@njit(cache=True, error_model="numpy", inline="always")
def _record(states, k, x, lo, n):
    """states[k, lo:lo+n] = the lanes' state x after step k, if the caller passed ``states`` (the
    branch is compiled out when it did not: numba prunes ``is None`` on an omitted argument)."""
    if states is not None:
        _scatter(x, lo, n, states[k], STATE_SIZE)


@njit(cache=True, error_model="numpy", inline="always")
def _load_block(X, force, torque, current, lo, n, x, u):
    """A block's state and inputs into its lanes (``n`` vehicles from ``lo``)."""
    _gather(X, lo, n, x, 0, STATE_SIZE)
    _gather_table(force, lo, n, u, 0, 3)
    _gather_table(torque, lo, n, u, 3, 3)
    _gather(current, lo, n, u, 6, 3)


def block_count(N, simd):
    """Number of blocks of N vehicles: of LANES vehicles (the last one partial) if simd, else of one."""
    return (N + LANES - 1) // LANES if simd else N


@functools.cache
def cf_advance(attitude_only: bool, lie: bool, simd: bool, parallel: bool):
    """The fused kernel of the explicit methods for one plant, kind of attitude update and block
    layout, compiled on first use: the flags are constants of the closure, so the compiled loops
    carry no branch on them (a runtime ``attitude_only`` alone made the one-lane code 3x slower).

    ``simd``: blocks of LANES vehicles (vectorised), else of one (scalar code, cheaper for tiny
    batches); the results are identical. ``parallel``: the blocks are shared among threads.

    The kernel, ``advance(X, force, torque, current, P, T, h, n_steps, n_chunks)``, advances every
    vehicle of X (N, 18) ``n_steps`` steps of size h with force, torque (N or 1, 3) held and the water
    at velocity ``current`` (N, 3); P: (N or 1, P_SIZE); T: the method's table. The blocks are split
    into ``n_chunks`` work units (1 for the serial kernel, at most the block count). It returns False
    (and changes nothing) if an input is not finite.

    With ``states`` (n_steps, N, 18), a C-contiguous float64 array, it also writes the state after
    each step k into ``states[k]`` (the sensors' sample instants inside one control step: one call
    instead of n_steps). That is a second compiled specialisation (numba compiles one per signature,
    on first use); without it the recording is compiled out, so the existing calls run the code they
    ran before.
    """
    width = LANES if simd else 1

    def advance(X, force, torque, current, P, T, h, n_steps, n_chunks, states=None):
        if not (all_within_input_limit(force) and all_within_input_limit(torque)):
            return False
        N = X.shape[0]
        S = T.shape[2]
        n_blocks = (N + width - 1) // width
        for c in prange(n_chunks):
            # Block arrays private to the chunk (shared ones would share a reference count), their
            # strides compile-time constants.
            x = np.empty((STATE_SIZE, width))
            xs = np.empty((STATE_SIZE, width))
            K = np.empty((S, RATES_SIZE, width))
            u = np.empty((INPUT_SIZE, width))
            p = np.empty((P.shape[1], width))
            w = np.empty((6, width))
            table = T.copy() if parallel else T  # threads: no shared reference count
            used = min(width, N)  # lanes any block of this call uses
            _broadcast(force, u, 0, used)
            _broadcast(torque, u, 3, used)
            _broadcast(P, p, 0, used)
            for blk in range(c * n_blocks // n_chunks, (c + 1) * n_blocks // n_chunks):
                lo = blk * width
                n = min(width, N - lo)
                _load_block(X, force, torque, current, lo, n, x, u)
                _gather_table(P, lo, n, p, 0, P.shape[1])  # usually one shared row (broadcast above)
                for k in range(n_steps):
                    for s in range(S):
                        _stage_state(s, x, table, lie, h, K, xs, w, n)
                        _stage_rates(s, xs, u, p, attitude_only, lie, K, n)
                    _stage_state(S, x, table, lie, h, K, xs, w, n)
                    for l in range(n):
                        for q in range(STATE_SIZE):
                            x[q, l] = xs[q, l]
                    _record(states, k, x, lo, n)
                _scatter(x, lo, n, X, STATE_SIZE)
        return True

    # One name per variant: compiled code that calls two variants (the envs' fused step) links each
    # under its own symbol, and each has its own cache file.
    advance.__qualname__ = f"cf_advance_{int(attitude_only)}{int(lie)}{int(simd)}{int(parallel)}"
    return njit(cache=True, error_model="numpy", parallel=parallel)(advance)


@njit(cache=True, error_model="numpy")
def cf_stage_state(i, X0, Xs, T, lie, h, K):
    """Stage i's state of every vehicle: X0, Xs (18, N) and K (S, 21, N), structure of arrays."""
    w = np.empty((6, X0.shape[1]))
    _stage_state(i, X0, T, lie, h, K, Xs, w, X0.shape[1])


@njit(cache=True, error_model="numpy")
def cf_stage_rates(i, Xs, U, P, attitude_only, lie, K):
    """Stage i's rates of every vehicle into K (S, 21, N); Xs (18, N), U (9, N), P (P_SIZE, N),
    structure of arrays. Returns False if an input is not finite."""
    if not all_finite(U):
        return False
    _stage_rates(i, Xs, U, P, attitude_only, lie, K, Xs.shape[1])
    return True


# ----------------------------------------------------------------- LGVI


@njit(cache=True, error_model="numpy", inline="always")
def _newton_update(g0, g1, g2, f0, f1, f2, p, l):
    """The Newton update d = (dG/df)^-1 G(f) of G(f) = g + g x f + (g.f) f - 2 J f (lane l's J)."""
    gf = g0 * f0 + g1 * f1 + g2 * f2
    c0, c1, c2 = _cross(g0, g1, g2, f0, f1, f2)
    j0, j1, j2 = _matvec(p, P_J, l, f0, f1, f2)
    G0 = g0 + c0 + gf * f0 - 2.0 * j0
    G1 = g1 + c1 + gf * f1 - 2.0 * j1
    G2 = g2 + c2 + gf * f2 - 2.0 * j2
    # dG/df = hat(g) + (g.f) I + f g^T - 2 J, solved by Cramer's rule (close to -2J: well posed)
    a00 = gf + f0 * g0 - 2.0 * p[P_J, l]
    a01 = -g2 + f0 * g1 - 2.0 * p[P_J + 1, l]
    a02 = g1 + f0 * g2 - 2.0 * p[P_J + 2, l]
    a10 = g2 + f1 * g0 - 2.0 * p[P_J + 3, l]
    a11 = gf + f1 * g1 - 2.0 * p[P_J + 4, l]
    a12 = -g0 + f1 * g2 - 2.0 * p[P_J + 5, l]
    a20 = -g1 + f2 * g0 - 2.0 * p[P_J + 6, l]
    a21 = g0 + f2 * g1 - 2.0 * p[P_J + 7, l]
    a22 = gf + f2 * g2 - 2.0 * p[P_J + 8, l]
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    inv_det = 1.0 / (a00 * c00 + a01 * c01 + a02 * c02)
    d0 = (G0 * c00 + G1 * (a02 * a21 - a01 * a22) + G2 * (a01 * a12 - a02 * a11)) * inv_det
    d1 = (G0 * c01 + G1 * (a00 * a22 - a02 * a20) + G2 * (a02 * a10 - a00 * a12)) * inv_det
    d2 = (G0 * c02 + G1 * (a01 * a20 - a00 * a21) + G2 * (a00 * a11 - a01 * a10)) * inv_det
    return d0, d1, d2


@njit(cache=True, error_model="numpy", inline="always")
def _cayley_solve(gf, p, active, n):
    """Newton on G(f) = 0 for lanes 0..n-1 in lock-step: gf (6, lanes) holds g (rows 0:3) and the
    start f (rows 3:6), which becomes the Cayley vector. A lane stops once its update is 1e-13 of f
    (quadratic convergence: f is then exact to round-off), so each lane takes exactly the iterates
    of a lone solve; the loop ends when every lane has converged (30 iterations at most)."""
    for l in range(n):
        active[l] = True
    for _ in range(30):
        remaining = False
        for l in range(n):
            f0, f1, f2 = gf[3, l], gf[4, l], gf[5, l]
            d0, d1, d2 = _newton_update(gf[0, l], gf[1, l], gf[2, l], f0, f1, f2, p, l)
            if active[l]:
                f0 -= d0
                f1 -= d1
                f2 -= d2
                gf[3, l], gf[4, l], gf[5, l] = f0, f1, f2
                active[l] = not (abs(d0) + abs(d1) + abs(d2) <= 1e-13 * (abs(f0) + abs(f1) + abs(f2)))
            remaining |= active[l]
        if not remaining:
            break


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
def _lgvi_begin(x, u, p, h, thesis, x_new, F, gf, active, n):
    """Lanes 0..n-1: solve for F (into F, 9 rows), write R_{k+1} = R_k F into x_new and a predicted
    Omega_{k+1}, used only to evaluate a state-dependent torque at k+1 (Omega_k for the thesis'
    scheme, as in its (8.11); J^-1 F^T (Pi_k + h tau_k), accurate to O(h^2), for ``lgvi``).
    gf (6, lanes) and active (lanes) are scratch."""
    for l in range(n):
        o0, o1, o2 = x[15, l], x[16, l], x[17, l]
        P0, P1, P2 = _matvec(p, P_J, l, o0, o1, o2)
        if thesis:  # (8.9): no forcing inside the implicit equation
            gf[0, l], gf[1, l], gf[2, l] = h * P0, h * P1, h * P2
        else:  # g = h Pi_k + h^2/2 tau_k
            m0, m1, m2 = restoring_torque(x, p, l)
            gf[0, l] = h * P0 + 0.5 * h * h * (u[3, l] + m0)
            gf[1, l] = h * P1 + 0.5 * h * h * (u[4, l] + m1)
            gf[2, l] = h * P2 + 0.5 * h * h * (u[5, l] + m2)
        gf[3, l], gf[4, l], gf[5, l] = 0.5 * h * o0, 0.5 * h * o1, 0.5 * h * o2
    _cayley_solve(gf, p, active, n)
    for l in range(n):
        e = _cayley_entries(gf[3, l], gf[4, l], gf[5, l])
        for q in range(9):
            F[q, l] = e[q]
        for q in range(STATE_SIZE):
            x_new[q, l] = x[q, l]
        for r in range(3):  # R_{k+1} = R_k F
            for c in range(3):
                x_new[3 + 3 * r + c, l] = (
                    x[3 + 3 * r, l] * F[c, l] + x[4 + 3 * r, l] * F[3 + c, l] + x[5 + 3 * r, l] * F[6 + c, l]
                )
        if not thesis:
            P0, P1, P2 = _matvec(p, P_J, l, x[15, l], x[16, l], x[17, l])
            m0, m1, m2 = restoring_torque(x, p, l)
            q0, q1, q2 = _matTvec(F, 0, l, P0 + h * (u[3, l] + m0), P1 + h * (u[4, l] + m1), P2 + h * (u[5, l] + m2))
            x_new[15, l], x_new[16, l], x_new[17, l] = _matvec(p, P_JINV, l, q0, q1, q2)


@njit(cache=True, error_model="numpy", inline="always")
def _lgvi_end(x, x_new, u, u_next, p, h, thesis, F, n):
    """Lanes 0..n-1: complete the step, Omega_{k+1} from the discrete momentum update, into x_new."""
    for l in range(n):
        P0, P1, P2 = _matvec(p, P_J, l, x[15, l], x[16, l], x[17, l])
        m0, m1, m2 = restoring_torque(x, p, l)
        if thesis:  # (8.11): J W1 = F^T J W0 + h M_b(R_k) + h/2 (tau^- + tau^+)
            q0, q1, q2 = _matTvec(F, 0, l, P0, P1, P2)
            q0 += h * m0 + 0.5 * h * (u[3, l] + u_next[3, l])
            q1 += h * m1 + 0.5 * h * (u[4, l] + u_next[4, l])
            q2 += h * m2 + 0.5 * h * (u[5, l] + u_next[5, l])
        else:  # Pi_{k+1} = F^T (Pi_k + h/2 tau_k) + h/2 tau_{k+1}
            q0, q1, q2 = _matTvec(
                F, 0, l, P0 + 0.5 * h * (u[3, l] + m0), P1 + 0.5 * h * (u[4, l] + m1), P2 + 0.5 * h * (u[5, l] + m2)
            )
            n0, n1, n2 = restoring_torque(x_new, p, l)
            q0 += 0.5 * h * (u_next[3, l] + n0)
            q1 += 0.5 * h * (u_next[4, l] + n1)
            q2 += 0.5 * h * (u_next[5, l] + n2)
        x_new[15, l], x_new[16, l], x_new[17, l] = _matvec(p, P_JINV, l, q0, q1, q2)


@functools.cache
def lgvi_advance(thesis: bool, simd: bool, parallel: bool):
    """The fused LGVI kernel (``thesis``: the thesis' update), compiled on first use as
    :func:`cf_advance`: ``advance(X, force, torque, current, P, h, n_steps, n_chunks, states=None)``,
    the inputs held over each step (tau^- = tau^+), ``states`` as there. It returns False on non-finite
    input."""
    width = LANES if simd else 1

    def advance(X, force, torque, current, P, h, n_steps, n_chunks, states=None):
        if not (all_within_input_limit(force) and all_within_input_limit(torque)):
            return False
        N = X.shape[0]
        n_blocks = (N + width - 1) // width
        for c in prange(n_chunks):
            x = np.empty((STATE_SIZE, width))
            x_new = np.empty((STATE_SIZE, width))
            F = np.empty((9, width))
            gf = np.empty((6, width))
            active = np.empty(width, dtype=np.bool_)
            u = np.empty((INPUT_SIZE, width))
            p = np.empty((P.shape[1], width))
            used = min(width, N)  # lanes any block of this call uses
            _broadcast(force, u, 0, used)
            _broadcast(torque, u, 3, used)
            _broadcast(P, p, 0, used)
            for blk in range(c * n_blocks // n_chunks, (c + 1) * n_blocks // n_chunks):
                lo = blk * width
                n = min(width, N - lo)
                _load_block(X, force, torque, current, lo, n, x, u)
                _gather_table(P, lo, n, p, 0, P.shape[1])  # usually one shared row (broadcast above)
                for k in range(n_steps):
                    _lgvi_begin(x, u, p, h, thesis, x_new, F, gf, active, n)
                    _lgvi_end(x, x_new, u, u, p, h, thesis, F, n)
                    x, x_new = x_new, x
                    _record(states, k, x, lo, n)
                _scatter(x, lo, n, X, STATE_SIZE)
        return True

    advance.__qualname__ = f"lgvi_advance_{int(thesis)}{int(simd)}{int(parallel)}"  # see cf_advance
    return njit(cache=True, error_model="numpy", parallel=parallel)(advance)


@njit(cache=True, error_model="numpy")
def lgvi_begin(X, U, P, h, thesis, X_new, F):
    """Batched :func:`_lgvi_begin`, structure of arrays: X, X_new (18, N), U (9, N), P (P_SIZE, N),
    F (9, N) output. Returns False on non-finite input."""
    if not all_finite(U):
        return False
    N = X.shape[1]
    _lgvi_begin(X, U, P, h, thesis, X_new, F, np.empty((6, N)), np.empty(N, dtype=np.bool_), N)
    return True


@njit(cache=True, error_model="numpy")
def lgvi_end(X, X_new, U, U_next, P, h, thesis, F):
    """Batched :func:`_lgvi_end` (arrays as in :func:`lgvi_begin`). Returns False on non-finite input."""
    if not all_finite(U_next):
        return False
    _lgvi_end(X, X_new, U, U_next, P, h, thesis, F, X.shape[1])
    return True
