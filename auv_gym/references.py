"""Reference trajectories: where the vehicle should be at time t, and with which rates (closed form).

A reference answers, for any time t (a float or an array of times), the dict

    b (3,), R (3, 3), nu (3,), Omega (3,), dnu (3,), dOmega (3,)

(with a leading axis for an array of times): position, attitude, body velocities nu_r = R_r^T b_r'
and Omega_r, and their time derivatives nu_r' and Omega_r', all exact (no numerical
differentiation or integration). Evaluation is compiled; a packed row of 24 floats
(b, R row-major, nu, Omega, dnu, dOmega) is what the environments read.

Paths are chains of :class:`Translation` and :class:`Rotation` segments, each an integral curve of
one of ODIN's decoupling vector fields, from rest to rest, timed by the quintic scaling
s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (zero rate and acceleration at both ends). Before t = 0 the
path waits at its start and after its last segment at its end.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from . import so3
from .so3 import right_multiply_exp
from .validation import positive_number

REF_SIZE = 24
REF_FIELDS = {"b": (0, 3), "R": (3, 12), "nu": (12, 15), "Omega": (15, 18), "dnu": (18, 21), "dOmega": (21, 24)}

_TRANSLATION, _ROTATION = 0.0, 1.0
# Segment table row: t0, T, kind, b0 (3), R0 (9, row-major), d (3): inertial displacement or body
# rotation vector (axis * angle).
_SEG_SIZE = 18


def _vector3(value, name):
    a = np.asarray(value, dtype=np.float64)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name} must be a finite 3-vector, got {value!r}")
    return a


@dataclass(frozen=True)
class Translation:
    """Pure translation at constant attitude, from rest to rest.

    Args:
        displacement: the 3-vector travelled (m).
        duration: seconds, > 0.
        frame: ``"inertial"`` (default) or ``"body"`` (the body axes at the segment's start).
    """

    displacement: tuple
    duration: float
    frame: str = "inertial"

    def __post_init__(self):
        object.__setattr__(self, "displacement", tuple(_vector3(self.displacement, "displacement")))
        object.__setattr__(self, "duration", positive_number(self.duration, "duration"))
        if self.frame not in ("inertial", "body"):
            raise ValueError(f"frame must be 'inertial' or 'body', got {self.frame!r}")


@dataclass(frozen=True)
class Rotation:
    """Pure rotation about a fixed body axis at a fixed position, from rest to rest.

    Args:
        axis: 0, 1 or 2 for body e1, e2, e3, or a non-zero body-frame 3-vector (normalised).
        angle: radians (any sign).
        duration: seconds, > 0.
    """

    axis: int | tuple
    angle: float
    duration: float

    def __post_init__(self):
        if isinstance(self.axis, int | np.integer):
            if self.axis not in (0, 1, 2):
                raise ValueError(f"axis must be 0, 1 or 2 (body e1, e2, e3) or a 3-vector, got {self.axis!r}")
            axis = np.eye(3)[int(self.axis)]
        else:
            axis = _vector3(self.axis, "axis")
            if np.linalg.norm(axis) == 0:
                raise ValueError("axis must be non-zero")
        object.__setattr__(self, "axis", tuple(axis / np.linalg.norm(axis)))
        if not (np.isscalar(self.angle) and np.isfinite(self.angle)):
            raise ValueError(f"angle must be a finite number (rad), got {self.angle!r}")
        object.__setattr__(self, "duration", positive_number(self.duration, "duration"))


class Reference:
    """Base class: subclasses implement :meth:`evaluate_packed`.

    A reference is defined for every t >= 0: past ``duration`` it holds its final pose at rest, so an
    episode that runs longer than its mission (a larger ``max_episode_steps``) asks the vehicle to hold.
    """

    duration: float = 0.0

    def evaluate_packed(self, t: np.ndarray, out: np.ndarray) -> None:  # pragma: no cover - interface
        """Write the packed reference (N, 24) at the times ``t`` (N,) into ``out``."""
        raise NotImplementedError

    def kernel(self):
        """``(evaluate, data)``: a compiled ``evaluate(t, data, out)`` that writes what
        :meth:`evaluate_packed` writes, and its data (a tuple of arrays), for compiled callers (the
        envs' fused step of one vehicle); None (the default) where the reference has none."""
        return None

    def packed(self, t) -> np.ndarray:
        """The packed reference rows (N, 24) at times ``t`` (a float gives N = 1)."""
        t = np.atleast_1d(np.asarray(t, dtype=np.float64))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise ValueError(f"t must be a finite time or 1-D array of times, got shape {t.shape}")
        out = np.empty((t.shape[0], REF_SIZE))
        self.evaluate_packed(t, out)
        return out

    def __call__(self, t) -> dict:
        """The reference at time t: dict of b, R, nu, Omega, dnu, dOmega (batched for an array t)."""
        scalar = np.ndim(t) == 0
        return unpack(self.packed(t), squeeze=scalar)


def unpack(rows: np.ndarray, squeeze: bool = False) -> dict:
    """Split packed reference rows (N, 24) into the dict of b, R, nu, Omega, dnu, dOmega."""
    n = rows.shape[0]
    out = {}
    for name, (a, b) in REF_FIELDS.items():
        v = rows[:, a:b].reshape((n, 3, 3) if name == "R" else (n, 3))
        out[name] = v[0] if squeeze else v
    return out


@njit(cache=True, error_model="numpy")
def _quintic(tau):
    """s, ds/dtau, d2s/dtau2 of s = 10 tau^3 - 15 tau^4 + 6 tau^5, with tau clamped to [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    t2 = tau * tau
    return (
        t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2),
        30.0 * t2 * (1.0 - 2.0 * tau + t2),
        60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2),
    )


@njit(cache=True, error_model="numpy")
def segment_row(t, table, n_seg, o):
    """Write the packed reference (24,) at time ``t`` of the first ``n_seg`` rows of a segment table
    (see :class:`SegmentPath`) into ``o``. The one evaluation of segment chains: SegmentPath and the
    drawn references of :mod:`auv_gym.trajectories` both call it."""
    k = 0  # the last segment started by t (the first one before it starts)
    while k + 1 < n_seg and t >= table[k + 1, 0]:
        k += 1
    seg = table[k]
    T = seg[1]
    s, ds, dds = _quintic((t - seg[0]) / T)
    rate, accel = ds / T, dds / (T * T)
    for q in range(REF_SIZE):
        o[q] = 0.0
    for q in range(3):
        o[q] = seg[3 + q]
    for q in range(9):
        o[3 + q] = seg[6 + q]
    d0, d1, d2 = seg[15], seg[16], seg[17]
    if seg[2] == _TRANSLATION:
        o[0] += s * d0
        o[1] += s * d1
        o[2] += s * d2
        for r in range(3):  # nu = R0^T b', nu' = R0^T b'' (constant attitude)
            col = seg[6 + r] * d0 + seg[9 + r] * d1 + seg[12 + r] * d2
            o[12 + r] = rate * col
            o[18 + r] = accel * col
    else:
        right_multiply_exp(o, 3, s * d0, s * d1, s * d2)
        o[15], o[16], o[17] = rate * d0, rate * d1, rate * d2
        o[21], o[22], o[23] = accel * d0, accel * d1, accel * d2


@njit(cache=True, error_model="numpy")
def _segments_eval(t, table, out):
    for n in range(t.shape[0]):
        segment_row(t[n], table, table.shape[0], out[n])


@njit(cache=True, error_model="numpy")
def _segments_kernel(t, data, out):
    """:meth:`SegmentPath.kernel`'s evaluation: data = (segment table,)."""
    _segments_eval(t, data[0], out)


class SegmentPath(Reference):
    """A chain of :class:`Translation` / :class:`Rotation` segments, each from rest to rest.

    Args:
        segments (Sequence[Translation | Rotation]): the segments, in order.
        start_position (array_like): b at t = 0, (3,) (m).
        start_attitude (array_like): R at t = 0, a (3, 3) rotation matrix.

    Example (the thesis' Mission 3)::

        SegmentPath([Rotation(1, -np.radians(20), 5.0), Translation((5, 0, 0), 30.0),
                     Translation((0, 2, 0), 12.0)])
    """

    def __init__(self, segments, start_position=(0.0, 0.0, 0.0), start_attitude=None):
        segments = list(segments)
        if not segments:
            raise ValueError("segments must hold at least one Translation or Rotation")
        for i, seg in enumerate(segments):
            if not isinstance(seg, Translation | Rotation):
                raise ValueError(f"segments[{i}] must be a Translation or a Rotation, got {seg!r}")
        b = _vector3(start_position, "start_position").copy()
        R = np.eye(3) if start_attitude is None else np.asarray(start_attitude, dtype=np.float64)
        if R.shape != (3, 3) or np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0:
            raise ValueError("start_attitude must be a 3x3 rotation matrix")
        table = np.zeros((len(segments), _SEG_SIZE))
        t0 = 0.0
        for i, seg in enumerate(segments):
            row = table[i]
            row[0], row[1] = t0, seg.duration
            row[3:6], row[6:15] = b, R.ravel()
            if isinstance(seg, Translation):
                d = np.asarray(seg.displacement)
                d = R @ d if seg.frame == "body" else d
                row[2], row[15:18] = _TRANSLATION, d
                b = b + d
            else:
                w = seg.angle * np.asarray(seg.axis)
                row[2], row[15:18] = _ROTATION, w
                R = R @ so3.exp(w)
            t0 += seg.duration
        self.segments = tuple(segments)
        self.duration = t0
        self.end_position, self.end_attitude = b, R
        self._table = table

    @property
    def table(self) -> np.ndarray:
        """The segment table (n_segments, 18), one row per segment: t0, T, kind (0 translation, 1
        rotation), b0 (3), R0 (9, row-major), d (3: inertial displacement or body rotation vector); a copy."""
        return self._table.copy()

    def evaluate_packed(self, t, out):
        _segments_eval(t, self._table, out)

    def kernel(self):
        return _segments_kernel, (self._table,)

    def __repr__(self):
        return f"SegmentPath({list(self.segments)!r})"


@njit(cache=True, error_model="numpy")
def _euler_linear_eval(t, c, out):
    for n in range(t.shape[0]):
        # Past the duration c[6] the reference holds its final attitude, at rest.
        moving = t[n] <= c[6]
        tn = t[n] if moving else c[6]
        dphi, dth, dpsi = (c[0], c[1], c[2]) if moving else (0.0, 0.0, 0.0)
        phi, th, psi = c[3] + c[0] * tn, c[4] + c[1] * tn, c[5] + c[2] * tn
        cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(th), math.sin(th), math.cos(psi), math.sin(psi)
        o = out[n]
        for q in range(REF_SIZE):
            o[q] = 0.0
        # R = Rz(psi) Ry(theta) Rx(phi)
        o[3], o[4], o[5] = cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf
        o[6], o[7], o[8] = sp * ct, sp * st * sf + cp * cf, sp * st * cf - cp * sf
        o[9], o[10], o[11] = -st, ct * sf, ct * cf
        # Omega_r and its rate, as printed in the thesis' Section 9.1.1 (constant Euler rates)
        o[15] = dphi - dpsi * st
        o[16] = dth * cf + dpsi * ct * sf
        o[17] = -dth * sf + dpsi * ct * cf
        o[21] = -ct * dpsi * dth
        o[22] = -sf * dth * dphi - st * sf * dpsi * dth + ct * cf * dpsi * dphi
        o[23] = -cf * dth * dphi - st * cf * dpsi * dth - ct * sf * dpsi * dphi


@njit(cache=True, error_model="numpy")
def _euler_linear_kernel(t, data, out):
    """:meth:`EulerLinearAttitude.kernel`'s evaluation: data = (coefficients,)."""
    _euler_linear_eval(t, data[0], out)


class EulerLinearAttitude(Reference):
    """Attitude-only reference whose (1,2,3) Euler angles are linear in t (thesis Section 9.1.1).

    phi = rates[0] t + offsets[0], theta = rates[1] t + offsets[1], psi = rates[2] t + offsets[2]
    (rad, rad/s); position fixed at the origin, nu_r = 0. Past ``duration`` it holds its final
    attitude at rest (like every reference: an episode longer than the mission ends holding).
    """

    def __init__(self, rates=(0.003, 0.004, 0.001), offsets=(-0.5, -0.9, 0.9), duration=600.0):
        self.duration = positive_number(duration, "duration", "s")
        self._coeffs = np.concatenate([_vector3(rates, "rates"), _vector3(offsets, "offsets"), [self.duration]])

    def evaluate_packed(self, t, out):
        _euler_linear_eval(t, self._coeffs, out)

    def kernel(self):
        return _euler_linear_kernel, (self._coeffs,)


def open_loop_control(ref: dict, params, attitude_only: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Feed-forward force and torque: the nominal model's inverse dynamics along the reference.

    ``ref`` is a reference dict (batched or not); returns (force, torque) of the same batch shape.
    ``attitude_only``: the Chapter 4 plant, without drag. See :func:`inverse_dynamics`.
    """
    g_r = ref["R"][..., 2, :]  # R_r^T e3
    return inverse_dynamics(ref["nu"], ref["Omega"], ref["dnu"], ref["dOmega"], g_r, params, attitude_only)


def inverse_dynamics(nu, Om, dnu, dOm, g, params, attitude_only=False):
    """Force and torque that make the nominal model follow (nu, Omega, nu', Omega') with gravity
    direction g = R^T e3 (all body frame, batched):

        phi = M nu' - (M nu) x Omega - D_nu(nu) nu - (W - B) g
        tau = J Omega' - (J Omega) x Omega - (M nu) x nu - D_Omega(Omega) Omega + r_CB x (B g)
    """
    M, J = params.M, params.J
    D_nu, D_Omega = (0.0, 0.0) if attitude_only else (params.D_nu, params.D_Omega)
    Mnu = nu @ M.T
    force = dnu @ M.T - so3.cross(Mnu, Om) - D_nu * np.abs(nu) * nu - (params.weight - params.buoyancy) * g
    torque = (
        dOm @ J.T
        - so3.cross(Om @ J.T, Om)
        - so3.cross(Mnu, nu)
        - D_Omega * np.abs(Om) * Om
        + so3.cross(params.r_cb_vector, params.buoyancy * g)
    )
    return force, torque
