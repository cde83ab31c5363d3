"""A batched invariant extended Kalman filter on SE_2(3) (Barrau & Bonnabel 2017), fusing the
sensors of :mod:`auv_gym.sensors` into pose, velocity and IMU biases with their covariance
(docs/sensors.md gives the equations and the reasons for this filter).

The state of one vehicle is X = (R, v, p) in SE_2(3) (attitude, inertial velocity v = R nu, position
b) and the IMU biases (b_g, b_a). The error is right-invariant, X = exp(eps) X_hat, with
eps = (eps_R, eps_v, eps_p) in the world frame, and beta = b - b_hat: 15 numbers with covariance P.
Between aiding measurements the error obeys eps' = A eps - Ad(X_hat) beta + noise, whose A does
not depend on the trajectory (gravity alone couples its blocks): the transition over many IMU
samples is exp(A T) in closed form plus a bias block. P is propagated once per chunk of
:data:`CHUNK` s of IMU time, at its end; a measurement inside a chunk is fused on the chunk-start
covariance through exp(A tau) (exact) and its correction moved to now the same way, the chunk's bias
coupling and noise so far left to the chunk's end (docs/sensors.md, "Propagation", argues why that
is small and the NEES test measures it).

Measurements, each fused as sequential rank-one rows (independent noises): the DVL (body velocity,
read in the world frame: H = [0, I, 0 | 0]), depth (a row of the position), the magnetometer (R^T m,
two rows normal to m in the world frame) and acoustic fixes of a past position. A fix taken at the ping time s and
received at t is compared with p_hat(t) - D, D the displacement the filter propagated between s and
t (a ring of past propagation sums), with the Jacobian mapped back to s to first order; fixes whose
innovation fails a chi-square gate are rejected.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from . import sensors as sn
from . import so3
from .so3 import exp_coefficients, exp_entries, exp_entries_from, log3
from .validation import positive_int, real_array

ERROR_SIZE = 15
"""The error state: rotation, velocity, position (world frame), gyro bias, accelerometer bias."""

# Estimate rows (N, _E_SIZE): R row-major, inertial v, p, b_g, b_a, the bias-corrected body rate.
_E_R, _E_V, _E_P, _E_BG, _E_BA, _E_W, _E_SIZE = 0, 9, 12, 15, 18, 21, 24
# Constants vector of the filter: noise densities squared, walks squared, measurement variances,
# the magnetometer's field, gravity, the fix gate.
(_K_GN, _K_AN, _K_GW, _K_AW, _K_DVL, _K_DEPTH, _K_FIX, _K_MAG, _K_M, _K_G, _K_GATE, _K_U, _K_SIZE) = (
    0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 12, 13, 19)  # fmt: skip
# Counters per vehicle (N, 6): DVL, depth, magnetometer updates, fixes accepted, fixes rejected,
# IMU samples.
CHUNK = 0.05
"""The IMU time (s) over which the covariance moves as one step, at its end, with the estimate there:
the bias coupling Ad(X_hat) and the noise it spreads change by a fraction of a percent over it for
ODIN's motions. The envs' default control step, so that in an env every chunk ends with a step."""
COUNTERS = ("dvl", "depth", "magnetometer", "fix_accepted", "fix_rejected", "imu")
ROW_WIDTH = 16
"""The covariance's stored row length: its 15 entries and one of padding (always 0), so that the loops
over a whole row, read as ``P.shape[2]`` (a run-time count: LLVM vectorises such a loop of 16, where it
unrolls one of a constant 15 into scalar code, numba leaving SLP vectorisation off), run as four
4-wide vector operations. The pad's products are 0 and nothing reads it."""


# --------------------------------------------------------------------------- small algebra


@njit(cache=True, error_model="numpy")
def _hat(w, M):
    """M = hat(w) (3x3)."""
    M[0, 0], M[0, 1], M[0, 2] = 0.0, -w[2], w[1]
    M[1, 0], M[1, 1], M[1, 2] = w[2], 0.0, -w[0]
    M[2, 0], M[2, 1], M[2, 2] = -w[1], w[0], 0.0


@njit(cache=True, error_model="numpy")
def _jacobian_coefficients(t2):
    """(B, C) of the left Jacobian of SO(3), J = I + B hat(w) + C hat(w)^2, for t2 = |w|^2."""
    if t2 < 1e-8:
        return 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
    t = math.sqrt(t2)
    return (1.0 - math.cos(t)) / t2, (t - math.sin(t)) / (t2 * t)


@njit(cache=True, error_model="numpy")
def _inverse_jacobian_coefficient(t2):
    """C of J^-1 = I - hat(w) / 2 + C hat(w)^2."""
    if t2 < 1e-6:
        return 1.0 / 12.0 + t2 / 720.0
    t = math.sqrt(t2)
    return 1.0 / t2 - (1.0 + math.cos(t)) / (2.0 * t * math.sin(t))


@njit(cache=True, error_model="numpy")
def _apply_series(w, x, out, b, c):
    """out = x + b (w x x) + c (w x (w x x))."""
    y0, y1, y2 = w[1] * x[2] - w[2] * x[1], w[2] * x[0] - w[0] * x[2], w[0] * x[1] - w[1] * x[0]
    z0, z1, z2 = w[1] * y2 - w[2] * y1, w[2] * y0 - w[0] * y2, w[0] * y1 - w[1] * y0
    out[0], out[1], out[2] = x[0] + b * y0 + c * z0, x[1] + b * y1 + c * z1, x[2] + b * y2 + c * z2


# --------------------------------------------------------------------------- propagation


@njit(cache=True, error_model="numpy", inline="always")
def _hat_entry(w0, w1, w2, x, y):
    """hat(w)[x, y]."""
    if x == y:
        return 0.0
    if x == 0:
        return -w2 if y == 1 else w1
    if x == 1:
        return w2 if y == 0 else -w0
    return -w1 if y == 0 else w0


@njit(cache=True, error_model="numpy")
def _chunk(E, P, i, h, k, W):
    """Vehicle i's covariance over one chunk of IMU time h (the chunk's end: now):
    P <- Phi P Phi^T + Q_d with Phi = [[F, G], [0, I]], F = exp(A h), G = -h F(h/2) Ad (the bias block;
    Ad = Ad(X_hat) restricted to the gyro and accelerometer inputs, at the estimate now) and
    Q_d = [[L h, 0], [0, walks^2 h I]], L the covariance of Ad (n_g, n_a) for isotropic white noise
    (the bias walks enter at the chunk's end: their coupling through G over a chunk is O(h^2) of a tiny
    variance). In blocks, P = [[A, B], [B^T, C]]: U = F B, B' = U + G C,
    A' = F A F^T + Z G^T + G Z^T + L h with Z = U + G C / 2 (= F A F^T + U G^T + G U^T + G C G^T + L h),
    C' = C + walks^2 h. The products run as row and column updates on the stored rows (ROW_WIDTH);
    the upper triangle is mirrored at the end. W (4, 15, 15) is scratch."""
    if h <= 0.0:
        return
    g = k[_K_G]
    Pi, G, Z = P[i], W[0], W[1]
    v0, v1, v2 = E[i, _E_V], E[i, _E_V + 1], E[i, _E_V + 2]
    p0, p1, p2 = E[i, _E_P], E[i, _E_P + 1], E[i, _E_P + 2]
    hh = 0.5 * h
    for b in range(3):  # G, column b (gyro): -h F(h/2) (R e_b, hat(v) R e_b, hat(p) R e_b); 3 + b (accel)
        c0, c1, c2 = E[i, _E_R + b], E[i, _E_R + 3 + b], E[i, _E_R + 6 + b]
        x0, x1, x2 = v1 * c2 - v2 * c1, v2 * c0 - v0 * c2, v0 * c1 - v1 * c0
        y0, y1, y2 = p1 * c2 - p2 * c1, p2 * c0 - p0 * c2, p0 * c1 - p1 * c0
        y0, y1, y2 = y0 + hh * x0 - 0.5 * hh * hh * g * c1, y1 + hh * x1 + 0.5 * hh * hh * g * c0, y2 + hh * x2
        x0, x1 = x0 - hh * g * c1, x1 + hh * g * c0
        G[0, b], G[1, b], G[2, b] = -h * c0, -h * c1, -h * c2
        G[3, b], G[4, b], G[5, b] = -h * x0, -h * x1, -h * x2
        G[6, b], G[7, b], G[8, b] = -h * y0, -h * y1, -h * y2
        G[0, 3 + b], G[1, 3 + b], G[2, 3 + b] = 0.0, 0.0, 0.0
        G[3, 3 + b], G[4, 3 + b], G[5, 3 + b] = -h * c0, -h * c1, -h * c2
        G[6, 3 + b], G[7, 3 + b], G[8, 3 + b] = -h * hh * c0, -h * hh * c1, -h * hh * c2
    for a in range(9):  # Z <- G C (for now)
        for b in range(6):
            Z[a, b] = 0.0
        for c in range(6):
            q = G[a, c]
            for b in range(6):
                Z[a, b] += q * Pi[9 + c, 9 + b]
    # F on the rows 0:9 of P (A and B): v += h G_e R, p += h v + h^2/2 G_e R, G_e x = g (-x_1, x_0, 0)
    for b in range(15):
        q0, q1 = Pi[0, b], Pi[1, b]
        for a in range(3):
            Pi[6 + a, b] += h * Pi[3 + a, b]
        Pi[6, b] -= 0.5 * h * h * g * q1
        Pi[7, b] += 0.5 * h * h * g * q0
        Pi[3, b] -= h * g * q1
        Pi[4, b] += h * g * q0
    for a in range(9):  # and on the columns 0:9 of A: F A F^T
        q0, q1 = Pi[a, 0], Pi[a, 1]
        for b in range(3):
            Pi[a, 6 + b] += h * Pi[a, 3 + b]
        Pi[a, 6] -= 0.5 * h * h * g * q1
        Pi[a, 7] += 0.5 * h * h * g * q0
        Pi[a, 3] -= h * g * q1
        Pi[a, 4] += h * g * q0
    for a in range(9):  # rows 0:9, columns 9:15 hold U = F B: Z = U + G C / 2, B' = U + G C
        for b in range(6):
            gc = Z[a, b]
            Z[a, b] = Pi[a, 9 + b] + 0.5 * gc
            Pi[a, 9 + b] += gc
    for a in range(9):  # A += Z G^T + G Z^T, upper triangle (G[0:3, 3:6] = 0: the accelerometer does not turn)
        for b in range(a, 9):
            s = 0.0
            for c in range(3):
                s += Z[a, c] * G[b, c] + G[a, c] * Z[b, c]
            if b >= 3:
                for c in range(3, 6):
                    s += Z[a, c] * G[b, c]
            if a >= 3:
                for c in range(3, 6):
                    s += G[a, c] * Z[b, c]
            Pi[a, b] += s
    sg, sa = k[_K_GN] * h, k[_K_AN] * h
    vv, pp, vp = v0 * v0 + v1 * v1 + v2 * v2, p0 * p0 + p1 * p1 + p2 * p2, v0 * p0 + v1 * p1 + v2 * p2
    for x in range(3):  # + L h, upper triangle: cov(a, b, c) of a = n, b = hat(v) n + m, c = hat(p) n
        vx = v0 if x == 0 else (v1 if x == 1 else v2)
        px = p0 if x == 0 else (p1 if x == 1 else p2)
        Pi[x, x] += sg
        for y in range(3):
            vy = v0 if y == 0 else (v1 if y == 1 else v2)
            py = p0 if y == 0 else (p1 if y == 1 else p2)
            eye = 1.0 if x == y else 0.0
            if y >= x:
                Pi[3 + x, 3 + y] += sg * (vv * eye - vx * vy) + sa * eye  # -hat(v)^2
                Pi[6 + x, 6 + y] += sg * (pp * eye - px * py)
            Pi[3 + x, 6 + y] += sg * (vp * eye - px * vy)  # -hat(v) hat(p)
            Pi[x, 3 + y] -= sg * _hat_entry(v0, v1, v2, x, y)
            Pi[x, 6 + y] -= sg * _hat_entry(p0, p1, p2, x, y)
    for a in range(3):
        Pi[9 + a, 9 + a] += k[_K_GW] * h
        Pi[12 + a, 12 + a] += k[_K_AW] * h
    for a in range(15):  # mirror the upper triangle
        for b in range(a + 1, 15):
            Pi[b, a] = Pi[a, b]


@njit(cache=True, error_model="numpy", inline="always")
def _rate(E, i, Y):
    """Vehicle i's bias-corrected gyro reading (rad/s)."""
    return (Y[i, sn.GYRO] - E[i, _E_BG], Y[i, sn.GYRO + 1] - E[i, _E_BG + 1], Y[i, sn.GYRO + 2] - E[i, _E_BG + 2])


@njit(cache=True, error_model="numpy", inline="always")
def _propagate(E, i, Y, dt, k, cum):
    """Vehicle i's mean over an IMU interval dt from its gyro and accelerometer readings (interval
    means, the specific force in the body frame at the interval's start): p += v dt + (R a + g e3)
    dt^2 / 2, v += (R a + g e3) dt, R <- R exp(hat(w dt)), with w, a the bias-corrected readings;
    the displacement is added to cum[i] (3,). One vehicle at a time, in the filter's loop over vehicles
    (the estimate's rows are vehicle-major, (N, 24): a loop across vehicles would not vectorise)."""
    w0, w1, w2 = _rate(E, i, Y)
    a0, a1, a2 = (Y[i, sn.ACCEL] - E[i, _E_BA], Y[i, sn.ACCEL + 1] - E[i, _E_BA + 1],
                  Y[i, sn.ACCEL + 2] - E[i, _E_BA + 2])  # fmt: skip
    f0 = E[i, _E_R] * a0 + E[i, _E_R + 1] * a1 + E[i, _E_R + 2] * a2
    f1 = E[i, _E_R + 3] * a0 + E[i, _E_R + 4] * a1 + E[i, _E_R + 5] * a2
    f2 = E[i, _E_R + 6] * a0 + E[i, _E_R + 7] * a1 + E[i, _E_R + 8] * a2 + k[_K_G]
    for a in range(3):
        f = f0 if a == 0 else (f1 if a == 1 else f2)
        d = E[i, _E_V + a] * dt + 0.5 * f * dt * dt
        E[i, _E_P + a] += d
        cum[i, a] += d
        E[i, _E_V + a] += f * dt
    x0, x1, x2 = w0 * dt, w1 * dt, w2 * dt
    t2 = x0 * x0 + x1 * x1 + x2 * x2
    ca, cb = exp_coefficients(t2)  # (its series below 0.05 rad, the rule)
    e = exp_entries_from(x0, x1, x2, t2, ca, cb)
    for r in range(3):
        q = _E_R + 3 * r
        m0, m1, m2 = E[i, q], E[i, q + 1], E[i, q + 2]
        E[i, q] = m0 * e[0] + m1 * e[3] + m2 * e[6]
        E[i, q + 1] = m0 * e[1] + m1 * e[4] + m2 * e[7]
        E[i, q + 2] = m0 * e[2] + m1 * e[5] + m2 * e[8]
    E[i, _E_W], E[i, _E_W + 1], E[i, _E_W + 2] = w0, w1, w2


# --------------------------------------------------------------------------- updates


@njit(cache=True, error_model="numpy", inline="always")
def _invert_small(A, m):
    """A[6:6+m, 0:m] = S^-1 for the m x m (m <= 3) symmetric positive definite S = A[3:3+m, 0:m]
    (cofactors)."""
    if m == 1:
        A[6, 0] = 1.0 / A[3, 0]
        return
    if m == 2:
        det = A[3, 0] * A[4, 1] - A[3, 1] * A[4, 0]
        A[6, 0], A[6, 1], A[7, 0], A[7, 1] = A[4, 1] / det, -A[3, 1] / det, -A[4, 0] / det, A[3, 0] / det
        return
    a, b, c, d, e, f, g, h, j = A[3, 0], A[3, 1], A[3, 2], A[4, 0], A[4, 1], A[4, 2], A[5, 0], A[5, 1], A[5, 2]
    c0, c1, c2 = e * j - f * h, f * g - d * j, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    A[6, 0], A[6, 1], A[6, 2] = c0 / det, (c * h - b * j) / det, (b * f - c * e) / det
    A[7, 0], A[7, 1], A[7, 2] = c1 / det, (a * j - c * g) / det, (c * d - a * f) / det
    A[8, 0], A[8, 1], A[8, 2] = c2 / det, (b * g - a * h) / det, (a * e - b * d) / det


@njit(cache=True, error_model="numpy")
def _kalman(E, P, i, H, r, noise, m, gate, tau, g, scratch):
    """Vehicle i's Kalman update with the m (<= 3) rows of H (3, 15; error columns 0:9), a measurement
    of the error now, residual r (3,), independent noise variances ``noise`` (m,).

    P is the covariance at the chunk's start, tau of IMU time ago (the chunk's propagation runs at its
    end, :func:`_chunk`): the error now is F(tau) eps_0 plus the bias coupling and noise of those tau
    seconds, at most a chunk's; the update reads H F(tau) on eps_0 (F = exp(A tau), exact) and
    neglects the rest (:data:`CHUNK`). With a finite ``gate``, the measurement is rejected (nothing
    changes, False returned) when r^T S^-1 r > gate, S = H P H^T + N. The rows are then fused one
    after another (independent noises: the same posterior as the joint update), each a symmetric
    rank-one downdate P <- P - w w^T with w = P h^T / sqrt(s), s = h P h^T + n, and the correction
    d += w (r - h d) / sqrt(s); d, a correction of eps_0, is moved to now by F(tau) and applied on
    the group: X_hat <- exp(d) X_hat, b_hat <- b_hat + d_b. ``scratch`` (12, ROW_WIDTH) is scratch."""
    # scratch rows: 0:3 H P, 3:6 S, 6:9 S^-1, 9 w, 10 d, 11 (3,) for _correct
    if tau > 0.0:  # H <- H F(tau); u G_e = g (u_1, -u_0, 0) for a row u
        for b in range(m):
            H[b, 0] += g * (tau * H[b, 4] + 0.5 * tau * tau * H[b, 7])
            H[b, 1] -= g * (tau * H[b, 3] + 0.5 * tau * tau * H[b, 6])
            for a in range(3):
                H[b, 3 + a] += tau * H[b, 6 + a]
    if gate < math.inf:
        for b in range(m):  # H P (m x 15) over the nonzero entries of H
            for a in range(15):
                scratch[b, a] = 0.0
            for c in range(9):
                q = H[b, c]
                if q != 0.0:
                    for a in range(15):
                        scratch[b, a] += q * P[i, c, a]
        for a in range(m):
            for b in range(m):
                s = noise[a] if a == b else 0.0
                for c in range(9):
                    s += H[a, c] * scratch[b, c]
                scratch[3 + a, b] = s
        _invert_small(scratch, m)
        d2 = 0.0
        for a in range(m):
            for b in range(m):
                d2 += r[a] * scratch[6 + a, b] * r[b]
        if not d2 <= gate:  # NaN fails too
            return False
    width = P.shape[2]  # ROW_WIDTH, read at run time: see ROW_WIDTH
    for a in range(width):
        scratch[10, a] = 0.0
    for b in range(m):
        for a in range(width):
            scratch[9, a] = 0.0
        for c in range(9):
            q = H[b, c]
            if q != 0.0:
                for a in range(15):
                    scratch[9, a] += q * P[i, c, a]
        s, e = noise[b], r[b]
        for c in range(9):
            s += H[b, c] * scratch[9, c]
            e -= H[b, c] * scratch[10, c]
        scale = 1.0 / math.sqrt(s)
        e *= scale
        for a in range(15):
            scratch[9, a] *= scale
            scratch[10, a] += scratch[9, a] * e
        for a in range(15):  # whole rows: P[c, a] - w_c w_a is P[a, c] - w_a w_c, so P stays exactly symmetric
            wa = scratch[9, a]
            for c in range(width):
                P[i, a, c] -= wa * scratch[9, c]
    if tau > 0.0:  # d[0:9] <- F(tau) d[0:9]
        q0, q1 = scratch[10, 0], scratch[10, 1]
        for a in range(3):
            scratch[10, 6 + a] += tau * scratch[10, 3 + a]
        scratch[10, 6] -= 0.5 * tau * tau * g * q1
        scratch[10, 7] += 0.5 * tau * tau * g * q0
        scratch[10, 3] -= tau * g * q1
        scratch[10, 4] += tau * g * q0
    _correct(E, i, scratch, 10)
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _correct(E, i, D, j):
    """X_hat <- exp(d[0:9]) X_hat on SE_2(3) (R <- Exp(d_R) R, v <- Exp(d_R) v + J(d_R) d_v, p alike),
    biases += d[9:15], for d = D[j] (15,)."""
    w0, w1, w2 = D[j, 0], D[j, 1], D[j, 2]
    e = exp_entries(w0, w1, w2)
    b, c = _jacobian_coefficients(w0 * w0 + w1 * w1 + w2 * w2)
    for at, dat in ((_E_V, 3), (_E_P, 6)):
        x0, x1, x2 = D[j, dat], D[j, dat + 1], D[j, dat + 2]  # J(w) x = x + b w x x + c w x (w x x)
        y0, y1, y2 = w1 * x2 - w2 * x1, w2 * x0 - w0 * x2, w0 * x1 - w1 * x0
        z0, z1, z2 = w1 * y2 - w2 * y1, w2 * y0 - w0 * y2, w0 * y1 - w1 * y0
        u0, u1, u2 = E[i, at], E[i, at + 1], E[i, at + 2]
        E[i, at] = e[0] * u0 + e[1] * u1 + e[2] * u2 + (x0 + b * y0 + c * z0)
        E[i, at + 1] = e[3] * u0 + e[4] * u1 + e[5] * u2 + (x1 + b * y1 + c * z1)
        E[i, at + 2] = e[6] * u0 + e[7] * u1 + e[8] * u2 + (x2 + b * y2 + c * z2)
    for col in range(3):
        r0, r1, r2 = E[i, _E_R + col], E[i, _E_R + 3 + col], E[i, _E_R + 6 + col]
        E[i, _E_R + col] = e[0] * r0 + e[1] * r1 + e[2] * r2
        E[i, _E_R + 3 + col] = e[3] * r0 + e[4] * r1 + e[5] * r2
        E[i, _E_R + 6 + col] = e[6] * r0 + e[7] * r1 + e[8] * r2
    for a in range(6):
        E[i, _E_BG + a] += D[j, 9 + a]


@njit(cache=True, error_model="numpy", inline="always")
def _clear(H):
    for a in range(3):
        for b in range(15):
            H[a, b] = 0.0


@njit(cache=True, error_model="numpy")
def _update_all(E, P, tc, tf, cum, ring_t, ring_c, head, counts, k, Y, fresh, stamp, scratch, W):
    """Every vehicle's filter step for the readings of one clock instant, vehicle by vehicle: the IMU
    interval first (the mean, :func:`_propagate`; the covariance's chunk closed once it holds
    :data:`CHUNK` s of IMU time), then each aiding reading's Kalman update (:func:`_kalman`): DVL, depth,
    magnetometer, acoustic fix (gated)."""
    n = E.shape[0]
    g = k[_K_G]
    H, r, noise = np.zeros((3, 15)), np.zeros(3), np.zeros(3)
    ps = np.empty(3)
    nring = ring_t.shape[1]
    for i in range(n):
        dt = stamp[i, sn.IMU_SLOT] - tf[i]
        if fresh[i, sn.IMU_SLOT] != 0 and dt > 0.0:  # the mean over the new IMU interval
            _propagate(E, i, Y, dt, k, cum)
            tc[i] += dt
            tf[i] = stamp[i, sn.IMU_SLOT]
            if tc[i] >= CHUNK - 1e-9:
                _chunk(E, P, i, tc[i], k, W)
                tc[i] = 0.0
            h = (head[i] + 1) % nring
            head[i] = h
            ring_t[i, h] = tf[i]
            for a in range(3):
                ring_c[i, h, a] = cum[i, a]
            counts[i, 5] += 1
        if fresh[i, sn.DVL_SLOT]:  # y = R^T v + n: in the world frame R_hat y - v_hat, H = [0, I, 0], noise sd^2 I
            _clear(H)
            for a in range(3):
                H[a, 3 + a] = 1.0
                r[a] = (E[i, _E_R + 3 * a] * Y[i, sn.DVL_VEL] + E[i, _E_R + 3 * a + 1] * Y[i, sn.DVL_VEL + 1]
                        + E[i, _E_R + 3 * a + 2] * Y[i, sn.DVL_VEL + 2] - E[i, _E_V + a])  # fmt: skip
                noise[a] = k[_K_DVL]
            if _kalman(E, P, i, H, r, noise, 3, math.inf, tc[i], g, scratch):
                counts[i, 0] += 1
        if fresh[i, sn.DEPTH_SLOT]:  # y = p_3: H = e3^T [-hat(p), 0, I]
            _clear(H)
            H[0, 0], H[0, 1], H[0, 8] = E[i, _E_P + 1], -E[i, _E_P], 1.0
            r[0] = Y[i, sn.DEPTH_AT] - E[i, _E_P + 2]
            noise[0] = k[_K_DEPTH]
            if _kalman(E, P, i, H, r, noise, 1, math.inf, tc[i], g, scratch):
                counts[i, 1] += 1
        if fresh[i, sn.MAG_SLOT]:  # y = R^T m + n: R_hat y - m = hat(m) eps_R + n', read along u1, u2 normal to m
            _clear(H)
            y0, y1, y2 = Y[i, sn.MAG_AT], Y[i, sn.MAG_AT + 1], Y[i, sn.MAG_AT + 2]
            for a in range(3):
                rw = E[i, _E_R + 3 * a] * y0 + E[i, _E_R + 3 * a + 1] * y1 + E[i, _E_R + 3 * a + 2] * y2 - k[_K_M + a]
                for b in range(2):
                    r[b] = rw * k[_K_U + 3 * b + a] if a == 0 else r[b] + rw * k[_K_U + 3 * b + a]
            for b in range(2):  # h_R = u x m
                u0, u1, u2 = k[_K_U + 3 * b], k[_K_U + 3 * b + 1], k[_K_U + 3 * b + 2]
                m0, m1, m2 = k[_K_M], k[_K_M + 1], k[_K_M + 2]
                H[b, 0], H[b, 1], H[b, 2] = u1 * m2 - u2 * m1, u2 * m0 - u0 * m2, u0 * m1 - u1 * m0
                noise[b] = k[_K_MAG]
            if _kalman(E, P, i, H, r, noise, 2, math.inf, tc[i], g, scratch):
                counts[i, 2] += 1
        if fresh[i, sn.FIX_SLOT]:
            s = stamp[i, sn.FIX_SLOT]
            best, gap = head[i], math.inf  # the ring entry nearest the ping
            for j in range(nring):
                dgap = abs(ring_t[i, j] - s)
                if dgap < gap:
                    best, gap = j, dgap
            lag = max(tf[i] - s, 0.0)
            for a in range(3):  # the displacement since the ping (the nearest entry, moved to the ping by v)
                v = E[i, _E_V + a]
                if gap < math.inf:
                    dsp = cum[i, a] - ring_c[i, best, a] - (s - ring_t[i, best]) * v
                else:
                    dsp = lag * v
                ps[a] = E[i, _E_P + a] - dsp  # the position at the ping, as the filter now believes it
            _clear(H)
            for a in range(3):  # H = [-hat(p_s), -lag I, I]
                for b in range(3):
                    H[a, b] = -_hat_entry(ps[0], ps[1], ps[2], a, b)
                H[a, 3 + a] = -lag
                H[a, 6 + a] = 1.0
                r[a] = Y[i, sn.FIX_POS + a] - ps[a]
                noise[a] = k[_K_FIX]
            if _kalman(E, P, i, H, r, noise, 3, k[_K_GATE], tc[i], g, scratch):
                counts[i, 3] += 1
            else:
                counts[i, 4] += 1


@njit(cache=True, error_model="numpy")
def _flush_all(E, P, tc, k, W):
    """Close every vehicle's open chunk now (the covariance at the filter's time)."""
    for i in range(P.shape[0]):
        if tc[i] > 0.0:
            _chunk(E, P, i, tc[i], k, W)
            tc[i] = 0.0


@njit(cache=True, error_model="numpy")
def _state_rows(E, out):
    """The estimate laid out as the simulator's state (N, 18): b, R, nu = R^T v, Omega."""
    for i in range(E.shape[0]):
        for a in range(3):
            out[i, a] = E[i, _E_P + a]
            out[i, 15 + a] = E[i, _E_W + a]
            out[i, 12 + a] = E[i, _E_R + a] * E[i, _E_V] + E[i, _E_R + 3 + a] * E[i, _E_V + 1] + E[
                i, _E_R + 6 + a] * E[i, _E_V + 2]  # fmt: skip
        for a in range(9):
            out[i, 3 + a] = E[i, _E_R + a]


@njit(cache=True, error_model="numpy", inline="always")
def position_attitude_deviations(P, i):
    """(sqrt(trace P_pp) (m), sqrt(trace P_RR) (rad)) of vehicle i's stored covariance P (N, 15,
    :data:`ROW_WIDTH`), as :meth:`Estimator.standard_deviations` computes them, for a compiled caller
    (the envs' estimated observation)."""
    return math.sqrt(P[i, 6, 6] + P[i, 7, 7] + P[i, 8, 8]), math.sqrt(P[i, 0, 0] + P[i, 1, 1] + P[i, 2, 2])


@njit(cache=True, error_model="numpy")
def _errors(E, X, biases, out):
    """eps with X = exp(eps) X_hat and beta = b - b_hat, per vehicle (N, 15)."""
    M, w, x, y = np.empty((3, 3)), np.empty(3), np.empty(3), np.empty(3)
    for i in range(E.shape[0]):
        for a in range(3):  # R R_hat^T
            for b in range(3):
                M[a, b] = (X[i, 3 + 3 * a] * E[i, _E_R + 3 * b] + X[i, 4 + 3 * a] * E[i, _E_R + 3 * b + 1]
                           + X[i, 5 + 3 * a] * E[i, _E_R + 3 * b + 2])  # fmt: skip
        log3(M, w)
        c = _inverse_jacobian_coefficient(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        for at, true_at in ((_E_V, -1), (_E_P, 0)):
            for a in range(3):
                if true_at < 0:  # v = R nu
                    tv = X[i, 3 + 3 * a] * X[i, 12] + X[i, 4 + 3 * a] * X[i, 13] + X[i, 5 + 3 * a] * X[i, 14]
                else:
                    tv = X[i, a]
                x[a] = tv - (M[a, 0] * E[i, at] + M[a, 1] * E[i, at + 1] + M[a, 2] * E[i, at + 2])
            _apply_series(w, x, y, -0.5, c)
            base = 3 if at == _E_V else 6
            for a in range(3):
                out[i, base + a] = y[a]
        for a in range(3):
            out[i, a] = w[a]
        for a in range(6):
            out[i, 9 + a] = biases[i, a] - E[i, _E_BG + a]


class Estimator:
    """The invariant EKF of N vehicles (see the module docstring and docs/sensors.md).

    Args:
        config: the :class:`auv_gym.sensors.Sensors` whose readings it fuses; its noise model is
            theirs (a filter tuned to its sensors). The IMU is required.
        num_envs: N.
        gate_probability: the chi-square gate on acoustic fixes: a fix whose normalised innovation
            squared exceeds the chi-square(3) quantile of this probability is rejected.

    Use: :meth:`reset` each vehicle with its true state and the errors drawn by
    :meth:`auv_gym.sensors.SensorSuite.initial_errors`, then after each
    :meth:`auv_gym.sensors.SensorSuite.sample` call :meth:`update` with the suite. Read
    :attr:`state` (N, 18, the simulator's layout: the estimated b, R, nu, Omega), :attr:`biases`,
    :meth:`covariance`.
    """

    def __init__(self, config: sn.Sensors, num_envs: int, gate_probability: float = 0.999):
        if not isinstance(config, sn.Sensors) or config.imu is None:
            raise ValueError(f"config must be an auv_gym.sensors.Sensors with an IMU, got {config!r}")
        if not (isinstance(gate_probability, float | int) and 0.0 < gate_probability <= 1.0):
            raise ValueError(f"gate_probability must be in (0, 1], got {gate_probability!r}")
        self.config, self.n = config, positive_int(num_envs, "num_envs")
        n, imu = self.n, config.imu
        k = np.zeros(_K_SIZE)
        k[_K_GN], k[_K_AN], k[_K_GW], k[_K_AW] = (imu.gyro_noise**2, imu.accel_noise**2, imu.gyro_bias_walk**2,
                                                  imu.accel_bias_walk**2)  # fmt: skip
        k[_K_DVL] = config.dvl.noise**2 if config.dvl is not None else 1.0
        k[_K_DEPTH] = config.depth.noise**2 if config.depth is not None else 1.0
        k[_K_FIX] = config.fix.noise**2 if config.fix is not None else 1.0
        if config.magnetometer is not None:
            m = config.magnetometer.field
            k[_K_MAG], k[_K_M : _K_M + 3] = config.magnetometer.noise**2, m
            u1 = np.cross(m, [0.0, 1.0, 0.0] if abs(m[1]) < 0.9 else [1.0, 0.0, 0.0])
            u1 /= np.linalg.norm(u1)
            k[_K_U : _K_U + 6] = np.concatenate([u1, np.cross(m, u1)])  # an orthonormal basis of the plane normal to m
        k[_K_G] = config.gravity
        from scipy.stats import chi2  # imported here: the envs import this module, and need no scipy.stats

        k[_K_GATE] = math.inf if gate_probability >= 1.0 else float(chi2.ppf(gate_probability, 3))
        self._k = k
        u = config.initial
        self._P0 = np.diag([u.tilt**2, u.tilt**2, u.heading**2] + [u.velocity**2] * 3 + [u.position**2] * 3
                           + [imu.gyro_bias**2] * 3 + [imu.accel_bias**2] * 3)  # fmt: skip
        latency = config.fix.latency if config.fix is not None else 0.0
        ring = int(math.ceil(latency * imu.rate)) + 4
        self._E = np.zeros((n, _E_SIZE))
        self._P = np.zeros((n, ERROR_SIZE, ROW_WIDTH))  # column 15 is padding, always 0: see ROW_WIDTH
        self._tc = np.zeros(n)  # IMU time since the covariance's chunk began (s)
        self._tf, self._cum = np.zeros(n), np.zeros((n, 3))
        self._ring_t, self._ring_c = np.full((n, ring), -np.inf), np.zeros((n, ring, 3))
        self._head = np.zeros(n, np.int64)
        self.counts = np.zeros((n, len(COUNTERS)), np.int64)
        """Per vehicle (N, 6), in :data:`COUNTERS` order: updates made by each sensor this episode."""
        self.state = np.zeros((n, 18))
        """The estimate (N, 18), laid out as the simulator's state: b, R (row-major), nu, Omega."""
        self._scratch = np.zeros((12, ROW_WIDTH))
        self._W = np.zeros((4, 15, 15))

    def reset(self, index, X_true, errors, t: float = 0.0) -> None:
        """Start the vehicles ``index`` (k,): the estimate X_hat = exp(-eps) X with eps = ``errors``
        (k, 9: rotation, velocity, position, as :meth:`auv_gym.sensors.SensorSuite.initial_errors`
        draws them) around the true packed states ``X_true`` (k, 18), zero bias estimates, the prior
        covariance of :class:`auv_gym.sensors.InitialUncertainty` and the IMU's turn-on biases, the
        filter's clock at ``t`` (s)."""
        index = np.atleast_1d(np.asarray(index, dtype=np.int64))
        k = index.shape[0]
        X = real_array(X_true, "X_true", (k, 18))
        eps = real_array(errors, "errors", (k, 9))
        R = X[:, 3:12].reshape(k, 3, 3)
        w = -eps[:, 0:3]
        e = so3.exp(w)
        t2 = np.einsum("ni,ni->n", w, w)
        small = t2 < 1e-8
        angle = np.sqrt(np.where(small, 1.0, t2))  # (not t: that is the filter's clock, set below)
        b = np.where(small, 0.5 - t2 / 24.0, (1.0 - np.cos(angle)) / np.where(small, 1.0, t2))
        c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (angle - np.sin(angle)) / (np.where(small, 1.0, t2) * angle))
        W = so3.hat(w)
        J = np.eye(3) + b[:, None, None] * W + c[:, None, None] * (W @ W)  # the left Jacobian J(w)
        rows = np.zeros((k, _E_SIZE))
        rows[:, _E_R : _E_R + 9] = (e @ R).reshape(k, 9)
        rows[:, _E_V : _E_V + 3] = np.einsum("nij,nj->ni", e, np.einsum("nij,nj->ni", R, X[:, 12:15]))
        rows[:, _E_V : _E_V + 3] -= np.einsum("nij,nj->ni", J, eps[:, 3:6])
        rows[:, _E_P : _E_P + 3] = np.einsum("nij,nj->ni", e, X[:, 0:3]) - np.einsum("nij,nj->ni", J, eps[:, 6:9])
        self._E[index] = rows
        self._P[index] = 0.0
        self._P[index, :, :ERROR_SIZE] = self._P0
        self._tc[index] = 0.0
        self._tf[index], self._cum[index] = t, 0.0
        self._ring_t[index], self._ring_c[index], self._head[index] = -np.inf, 0.0, 0
        self.counts[index] = 0
        _state_rows(self._E, self.state)

    def update(self, suite: sn.SensorSuite) -> None:
        """Fuse the readings the suite took at its last :meth:`~auv_gym.sensors.SensorSuite.sample`
        (every vehicle; those with nothing fresh are left as they are), then refresh :attr:`state`."""
        if suite.n != self.n:
            raise ValueError(f"suite has {suite.n} vehicles, the estimator {self.n}")
        _update_all(*self.kernel_parts(), suite.readings, suite.fresh, suite.stamps, self._scratch, self._W)
        _state_rows(self._E, self.state)

    def sense_and_update(self, suite: sn.SensorSuite, states: np.ndarray, clocks: np.ndarray) -> None:
        """For each of k clock instants j in turn, ``suite.sample(clocks[j], states[j])`` then
        :meth:`update`: the same numbers, bit for bit, with the arguments checked once and :attr:`state`
        refreshed once, at the end (what an env does over a control step, after its k physics steps).
        ``states`` (k, N, 18): the true packed states at the instants, read-only C-contiguous float64
        (as :attr:`auv_gym.simulator.Simulator.state_array`: one compiled specialisation for both);
        ``clocks`` (k, N): the vehicles' episode times (s), C-contiguous float64."""
        k = clocks.shape[0] if clocks.__class__ is np.ndarray and clocks.ndim == 2 else -1
        for name, a, shape in (("states", states, (k, self.n, 18)), ("clocks", clocks, (k, self.n))):
            if not (a.__class__ is np.ndarray and a.shape == shape and a.dtype == np.float64 and a.flags.c_contiguous):
                raise ValueError(f"{name} must be a C-contiguous float64 array of shape {shape} (k instants), got "
                                 f"{getattr(a, 'shape', a)!r}")  # fmt: skip
        if states.flags.writeable:
            raise ValueError("states must be a read-only view (see Estimator.sense_and_update)")
        if suite.n != self.n:
            raise ValueError(f"suite has {suite.n} vehicles, the estimator {self.n}")
        if not np.isfinite(clocks).all():
            raise ValueError("clocks must be finite episode times (s)")
        sensors, filter_parts = suite.kernel_parts(), self.kernel_parts()
        readings = (suite.readings, suite.fresh, suite.stamps)
        for j in range(k):
            sn._sample(*sensors, clocks[j], states[j], *readings, suite._Z, suite._raw)
            _update_all(*filter_parts, *readings, self._scratch, self._W)
        _state_rows(self._E, self.state)

    def kernel_parts(self) -> tuple:
        """The filter's arrays as :func:`_update_all` takes them before the readings (for a compiled
        caller of its own)."""
        return (self._E, self._P, self._tc, self._tf, self._cum, self._ring_t, self._ring_c, self._head, self.counts,
                self._k)  # fmt: skip

    def covariance(self) -> np.ndarray:
        """The error covariance P (N, 15, 15) at the filter's time (each vehicle's accumulated
        propagation applied first), in :data:`ERROR_SIZE` order: rotation, velocity, position (world
        frame), gyro bias, accelerometer bias (a copy)."""
        _flush_all(self._E, self._P, self._tc, self._k, self._W)
        return self._P[:, :, :ERROR_SIZE].copy()

    def standard_deviations(self, index=None) -> np.ndarray:
        """The filter's position and attitude standard deviations (k, 2) of the vehicles ``index`` (all
        by default): sqrt(trace P_pp) (m) and sqrt(trace P_RR) (rad), the RMS of |b - b_hat| and of the
        attitude angle for a consistent filter. Read from P as it is held, at each vehicle's latest chunk
        end (:data:`CHUNK`; in the envs with the default control_dt of 0.05 s, the control step's end),
        without propagating it, so reading it changes nothing."""
        P = self._P if index is None else self._P[index]
        out = np.empty((P.shape[0], 2))
        out[:, 0] = np.sqrt(P[:, 6, 6] + P[:, 7, 7] + P[:, 8, 8])
        out[:, 1] = np.sqrt(P[:, 0, 0] + P[:, 1, 1] + P[:, 2, 2])
        return out

    @property
    def biases(self) -> np.ndarray:
        """The estimated IMU biases (N, 6): gyro (rad/s), accelerometer (m/s^2) (a copy)."""
        return self._E[:, _E_BG : _E_BA + 3].copy()

    @property
    def velocity(self) -> np.ndarray:
        """The estimated inertial velocity R nu (N, 3), m/s (a copy)."""
        return self._E[:, _E_V : _E_V + 3].copy()

    def errors(self, X_true, biases_true) -> np.ndarray:
        """The estimation error (N, 15): eps with X = exp(eps) X_hat (rotation, velocity, position in
        the world frame), then b - b_hat, for the true packed states ``X_true`` (N, 18) and true IMU
        biases ``biases_true`` (N, 6) (:attr:`auv_gym.sensors.SensorSuite.biases`)."""
        X = real_array(X_true, "X_true", (self.n, 18))
        b = real_array(biases_true, "biases_true", (self.n, 6))
        out = np.empty((self.n, ERROR_SIZE))
        _errors(self._E, X, b, out)
        return out

    def nees(self, X_true, biases_true) -> np.ndarray:
        """The normalised estimation error squared eps^T P^-1 eps per vehicle (N,): chi-square with
        15 degrees of freedom for a consistent filter."""
        e = self.errors(X_true, biases_true)
        P = self.covariance()
        return np.einsum("ni,ni->n", e, np.linalg.solve(P, e[..., None])[..., 0])
