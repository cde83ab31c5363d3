"""Navigation sensors: an IMU, a DVL, a pressure depth sensor, acoustic position fixes and a
magnetometer, sampled from the true state on the simulation clock (docs/sensors.md).

Each sensor is a frozen dataclass of data (:class:`IMU`, :class:`DVL`, :class:`Depth`,
:class:`AcousticFix`, :class:`Magnetometer`), bundled with the navigation system's initial
uncertainty (:class:`InitialUncertainty`) by :class:`Sensors`; docs/sensors.md gives the source of
every default. :class:`SensorSuite` holds the batched state of N vehicles and samples them all in one
compiled call, :meth:`SensorSuite.sample`, given each vehicle's episode time and true state.

Clock. The suite is driven at the instants of a clock of step ``clock_dt`` (the simulator's sim_dt),
not at the control rate. A sensor of rate f samples at the first clock instant at or after each of
its due times phase + k / f, so its mean rate is exactly f and its jitter is below one clock step;
each reading carries the time at which it was taken. A rate above 1 / clock_dt is refused.

IMU. Real IMUs output increments (delta-angle, delta-velocity) integrated internally at kHz rates.
This one does the same from the truth, exactly: over the interval [t0, t1] since its last sample the
gyro reports log(R(t0)^T R(t1)) / (t1 - t0) and the accelerometer R(t0)^T (v(t1) - v(t0) - g e3
(t1 - t0)) / (t1 - t0), with v = R nu the inertial velocity: the interval means of the body rate and
of the specific force f = nu' + Omega x nu - g R^T e3 (e3 down, so a vehicle at rest reads -g R^T e3,
"up"), resolved in the body frame at t0. These are the integrals of the model's state derivative, so
they hold whatever the input did inside the interval (a control step's jump included) and need no
acceleration from the caller. To each, the sensor adds its bias (a random walk) and white noise.

Random numbers. Each vehicle has one xoshiro256++ stream per sensor and one for the initial estimate
(:data:`STREAMS`), seeded afresh at every reset with 256 bits each (:meth:`SensorSuite.reset`
draws them from the env's ``np_random``, as :mod:`auv_gym.disturbances` does), and a sensor draws a
fixed number of numbers per sample. So a vehicle's readings depend only on its seed and its own true
state: not on N, its position in the batch, or which other sensors are on. Normals are numpy's
ziggurat, from :func:`auv_gym.disturbances.fill_normals`' code (the IMU's 12 per sample in its order:
one number per normal, then the rare misses; so every vehicle's are drawn in one vectorised pass).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from .disturbances import (
    _LOW8,
    _LOW52,
    _TO_DOUBLE,
    _U1,
    _U8,
    _U9,
    _U11,
    _ZIG_K,
    _ZIG_W,
    _finish_normal,
    _xoshiro,
    fill_normals,
)
from .params import ODIN
from .so3 import log3
from .validation import nonnegative_number, positive_int, positive_number, read_only, real_array

STREAMS = ("imu", "dvl", "depth", "fix", "magnetometer", "initial")
"""The per-vehicle random streams, in the order of their seed words (256 bits = 4 words each)."""
SEED_WORDS = 4 * len(STREAMS)

# Sensor slots: rows of the fresh / stamp arrays, and the stream index.
IMU_SLOT, DVL_SLOT, DEPTH_SLOT, FIX_SLOT, MAG_SLOT = 0, 1, 2, 3, 4
_INIT_STREAM = 5
_SLOTS = 5

# The readings row (N, READINGS_SIZE): gyro, accelerometer, DVL, depth, fix, magnetometer.
GYRO, ACCEL, DVL_VEL, DEPTH_AT, FIX_POS, MAG_AT, READINGS_SIZE = 0, 3, 6, 9, 10, 13, 16

GRAVITY = ODIN.weight / ODIN.mass
"""g (m/s^2) as the model has it: W = m g for ODIN (docs/model.md), 9.8102."""

_DEG = math.pi / 180.0
_G0 = 9.80665  # the standard gravity of datasheets' "g" units


def _check_nonneg(obj, *names):
    for name in names:
        object.__setattr__(obj, name, nonnegative_number(getattr(obj, name), f"{type(obj).__name__}.{name}"))


def _check_rate(obj):
    object.__setattr__(obj, "rate", positive_number(obj.rate, f"{type(obj).__name__}.rate", "Hz"))


@dataclass(frozen=True)
class IMU:
    """A strapdown MEMS IMU at the centre of gravity, axes along the body axes.

    Each axis: reading = truth + bias + white noise, the bias a random walk started at a turn-on bias.
    ``rate`` (Hz); ``gyro_noise`` (rad/s/sqrt(Hz)) and ``accel_noise`` (m/s^2/sqrt(Hz)) are noise
    densities (a sample over an interval dt has standard deviation density / sqrt(dt));
    ``gyro_bias`` (rad/s) and ``accel_bias`` (m/s^2) are the standard deviations of the turn-on bias,
    drawn per episode; ``gyro_bias_walk`` (rad/s/sqrt(s)) and ``accel_bias_walk`` (m/s^2/sqrt(s))
    the random walks' densities (the bias moves by walk sqrt(dt) per sample).
    """

    rate: float = 100.0
    gyro_noise: float = 0.007 * _DEG
    accel_noise: float = 120e-6 * _G0
    gyro_bias: float = 0.05 * _DEG
    accel_bias: float = 1e-3 * _G0
    gyro_bias_walk: float = 10.0 * _DEG / 3600.0 / 10.0
    accel_bias_walk: float = 0.03e-3 * _G0 / 10.0

    def __post_init__(self):
        _check_rate(self)
        _check_nonneg(self, "gyro_noise", "accel_noise", "gyro_bias", "accel_bias", "gyro_bias_walk",
                      "accel_bias_walk")  # fmt: skip


def _check_outages(obj):
    try:
        spans = tuple((float(a), float(b)) for a, b in obj.outages)
    except (TypeError, ValueError):
        spans = None
    if spans is None or any(not (math.isfinite(a) and math.isfinite(b) and 0 <= a < b) for a, b in spans):
        raise ValueError(f"DVL.outages must be (start, end) pairs of episode times with 0 <= start < end (s), "
                         f"got {obj.outages!r}")  # fmt: skip
    object.__setattr__(obj, "outages", spans)


@dataclass(frozen=True)
class DVL:
    """A Doppler velocity log: the body velocity over ground nu, with white noise, while it holds
    bottom lock (at the centre of gravity, axes along the body axes).

    ``rate`` (Hz); ``noise`` (m/s, per axis, per sample). Bottom lock is a two-state Markov chain
    checked at each due sample: a locked DVL loses lock with probability dt / ``mean_lock`` (s), an
    unlocked one regains it with probability dt / ``mean_dropout`` (s) (0 turns random dropouts off).
    ``outages``: (start, end) pairs of episode time (s) without lock, whatever the chain says (a
    trench, a steep slope; the tests use one).
    """

    rate: float = 8.0
    noise: float = 0.01
    mean_lock: float = 300.0
    mean_dropout: float = 5.0
    outages: tuple = ()

    def __post_init__(self):
        _check_rate(self)
        _check_nonneg(self, "noise", "mean_dropout")
        object.__setattr__(self, "mean_lock", positive_number(self.mean_lock, "DVL.mean_lock", "s"))
        _check_outages(self)


@dataclass(frozen=True)
class Depth:
    """A pressure sensor, its reading converted to depth b_3 (m, e3 down): ``rate`` (Hz), white
    ``noise`` (m). The conversion's constant offset (atmospheric pressure, water density) is taken
    as calibrated at the surface."""

    rate: float = 10.0
    noise: float = 0.01

    def __post_init__(self):
        _check_rate(self)
        _check_nonneg(self, "noise")


@dataclass(frozen=True)
class AcousticFix:
    """Acoustic position fixes (USBL or LBL): the inertial position b at the ping, delivered
    ``latency`` s later, at ``rate`` (Hz).

    ``noise`` (m, per axis). With probability ``outlier_probability`` a fix is an outlier (a
    multipath reply), its error drawn with standard deviation ``outlier_noise`` (m) instead. The
    latency must be shorter than the period (a fix arrives before the next ping).
    """

    rate: float = 1.0
    noise: float = 1.0
    latency: float = 0.5
    outlier_probability: float = 0.05
    outlier_noise: float = 10.0

    def __post_init__(self):
        _check_rate(self)
        _check_nonneg(self, "noise", "latency", "outlier_noise")
        p = nonnegative_number(self.outlier_probability, "AcousticFix.outlier_probability")
        if p > 1:
            raise ValueError(f"AcousticFix.outlier_probability must be in [0, 1], got {p!r}")
        if self.latency >= 1.0 / self.rate:
            raise ValueError(f"AcousticFix.latency ({self.latency:g} s) must be shorter than the period "
                             f"1 / rate = {1.0 / self.rate:g} s")  # fmt: skip


@dataclass(frozen=True)
class Magnetometer:
    """A calibrated magnetometer: the unit direction of the Earth's field in body axes, R^T m, with
    white ``noise`` (per axis, unitless: a fraction of the field). ``inclination`` (rad, positive
    down) and ``declination`` (rad, east of e1) place m in the inertial frame."""

    rate: float = 10.0
    noise: float = 0.02
    inclination: float = 60.0 * _DEG
    declination: float = 0.0

    def __post_init__(self):
        _check_rate(self)
        _check_nonneg(self, "noise")
        for name in ("inclination", "declination"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and abs(value) <= math.pi):
                raise ValueError(f"Magnetometer.{name} must be a finite angle in [-pi, pi] (rad), got {value!r}")

    @property
    def field(self) -> np.ndarray:
        """The field's unit direction m in the inertial frame (3,)."""
        ci = math.cos(self.inclination)
        return np.array([ci * math.cos(self.declination), ci * math.sin(self.declination),
                         math.sin(self.inclination)])  # fmt: skip


@dataclass(frozen=True)
class InitialUncertainty:
    """The navigation system's uncertainty at the start of an episode (standard deviations):
    ``tilt`` (rad, roll and pitch), ``heading`` (rad), ``velocity`` (m/s, per axis), ``position``
    (m, per axis). The initial estimate is drawn from it around the truth
    (:meth:`SensorSuite.initial_estimate`); the initial bias estimates are zero, their uncertainty
    the IMU's turn-on bias."""

    tilt: float = 1.0 * _DEG
    heading: float = 5.0 * _DEG
    velocity: float = 0.05
    position: float = 1.0

    def __post_init__(self):
        _check_nonneg(self, "tilt", "heading", "velocity", "position")


_PARTS = {"imu": IMU, "dvl": DVL, "depth": Depth, "fix": AcousticFix, "magnetometer": Magnetometer}


@dataclass(frozen=True)
class Sensors:
    """The sensor suite's configuration: each sensor its dataclass, or None (absent); ``initial``
    the initial uncertainty; ``gravity`` (m/s^2) the g of the model (W = m g)."""

    imu: IMU | None = field(default_factory=IMU)
    dvl: DVL | None = field(default_factory=DVL)
    depth: Depth | None = field(default_factory=Depth)
    fix: AcousticFix | None = field(default_factory=AcousticFix)
    magnetometer: Magnetometer | None = field(default_factory=Magnetometer)
    initial: InitialUncertainty = field(default_factory=InitialUncertainty)
    gravity: float = GRAVITY

    def __post_init__(self):
        for part, cls in _PARTS.items():
            value = getattr(self, part)
            if value is not None and not isinstance(value, cls):
                raise ValueError(f"Sensors.{part} must be an auv_gym.sensors.{cls.__name__} or None, got {value!r}")
        if not isinstance(self.initial, InitialUncertainty):
            raise ValueError(f"Sensors.initial must be an InitialUncertainty, got {self.initial!r}")
        object.__setattr__(self, "gravity", positive_number(self.gravity, "Sensors.gravity", "m/s^2"))

    def rates(self) -> np.ndarray:
        """Each slot's rate (Hz), 0 for an absent sensor (5,)."""
        return np.array([0.0 if getattr(self, p) is None else getattr(self, p).rate for p in _PARTS])


# --------------------------------------------------------------------------- compiled sampling

# Constants vector of the sampling kernel.
(_C_RATE, _C_GYRO_N, _C_ACC_N, _C_GYRO_B0, _C_ACC_B0, _C_GYRO_W, _C_ACC_W, _C_DVL_N, _C_DVL_LOCK, _C_DVL_DROP,
 _C_DEPTH_N, _C_FIX_N, _C_FIX_LAT, _C_FIX_P, _C_FIX_OUT, _C_MAG_N, _C_MAG_M, _C_G, _C_SIZE) = (
    0, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20, 23, 24)  # fmt: skip

# Per-vehicle state rows (N, _V_SIZE): the IMU's anchor (R row-major, inertial v at its last sample,
# time), the true biases, the DVL's lock, the pending fix (position, ping time, flag), next due times.
_V_R, _V_V, _V_T, _V_BIAS, _V_LOCK, _V_FIX, _V_FIX_T, _V_PENDING, _V_DUE, _V_STARTED, _V_SIZE = (
    0, 9, 12, 13, 19, 20, 23, 24, 25, 30, 31)  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _raw(S, s, i):
    """The next 64-bit output of vehicle i's stream s, S (streams, 4, N) of xoshiro256++ states."""
    out, S[s, 0, i], S[s, 1, i], S[s, 2, i], S[s, 3, i] = _xoshiro(S[s, 0, i], S[s, 1, i], S[s, 2, i], S[s, 3, i])
    return out


@njit(cache=True, error_model="numpy", inline="always")
def _uniform(S, s, i):
    """A uniform double in [0, 1) from vehicle i's stream s (53 bits)."""
    return np.float64(_raw(S, s, i) >> _U11) * _TO_DOUBLE


@njit(cache=True, error_model="numpy", inline="always")
def _normal(S, s, i):
    """One standard normal from vehicle i's stream s: the ziggurat's fast path inline, its rare slow
    path (about 1 draw in 100) by :mod:`auv_gym.disturbances`' own code."""
    r = _raw(S, s, i)
    idx = r & _LOW8
    rabs = (r >> _U9) & _LOW52
    if rabs < _ZIG_K[idx]:
        x = np.float64(rabs) * _ZIG_W[idx]
        return -x if (r >> _U8) & _U1 else x
    return _finish_normal(S[s], i, r)


@njit(cache=True, error_model="numpy")
def _imu_normals_one(S, i, Z, raw):
    """Vehicle i's IMU normals of one sample into Z[:, i] (12,), drawn as
    :func:`auv_gym.disturbances.fill_normals` draws a column: one 64-bit number per normal, in order,
    then the ziggurat's rare misses finished in order with further draws (so a vehicle's numbers are
    the same whether it draws alone or with the whole batch)."""
    missed = False
    for j in range(Z.shape[0]):
        r = _raw(S, IMU_SLOT, i)
        idx = r & _LOW8
        rabs = (r >> _U9) & _LOW52
        x = np.float64(rabs) * _ZIG_W[idx]
        x = -x if (r >> _U8) & _U1 else x
        hit = rabs < _ZIG_K[idx]
        Z[j, i] = x if hit else np.nan
        raw[j, i] = r
        missed |= not hit
    if missed:
        for j in range(Z.shape[0]):
            if Z[j, i] != Z[j, i]:
                Z[j, i] = _finish_normal(S[IMU_SLOT], i, raw[j, i])


@njit(cache=True, error_model="numpy")
def _seed(S, words, s, i):
    """Vehicle i's stream s from four seed words (an all-zero state, which xoshiro cannot leave, is
    replaced)."""
    for k in range(4):
        S[s, k, i] = words[k]
    if S[s, 0, i] == 0 and S[s, 1, i] == 0 and S[s, 2, i] == 0 and S[s, 3, i] == 0:
        S[s, 0, i] = np.uint64(1)


@njit(cache=True, error_model="numpy")
def _reset_vehicles(V, S, c, words, index):
    """Vehicle index[j]'s new episode: its streams seeded with words[j] (k, 24), its turn-on biases
    drawn (IMU stream), its lock on, its sensors' phases drawn (uniform in a period, each from its own
    stream; the IMU's first sample one period in)."""
    for j in range(index.shape[0]):
        i = index[j]
        for s in range(6):
            _seed(S, words[j, 4 * s : 4 * s + 4], s, i)
        V[i, :] = 0.0
        for k in range(3):
            V[i, _V_BIAS + k] = c[_C_GYRO_B0] * _normal(S, IMU_SLOT, i)
        for k in range(3):
            V[i, _V_BIAS + 3 + k] = c[_C_ACC_B0] * _normal(S, IMU_SLOT, i)
        V[i, _V_LOCK] = 1.0
        V[i, _V_DUE + IMU_SLOT] = 1.0 / c[_C_RATE] if c[_C_RATE] > 0 else math.inf
        for s in range(1, _SLOTS):
            rate = c[_C_RATE + s]
            u = _uniform(S, s, i)
            V[i, _V_DUE + s] = u / rate if rate > 0 else math.inf


@njit(cache=True, error_model="numpy", inline="always")
def _in_outage(outages, t):
    for k in range(outages.shape[0]):
        if outages[k, 0] <= t < outages[k, 1]:
            return True
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _due(V, i, slot, t, rate):
    """Whether sensor ``slot`` of vehicle i samples at t; if so its next due time moves on by whole
    periods past t (one sample per call)."""
    due = V[i, _V_DUE + slot]
    if t < due - 1e-9:
        return False
    period = 1.0 / rate
    while due <= t + 1e-9:
        due += period
    V[i, _V_DUE + slot] = due
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _imu_turn(V, X, i):
    """R0^T R1 of vehicle i's IMU interval (its anchor's attitude, the attitude now), row-major."""
    R0 = _V_R
    return (V[i, R0] * X[i, 3] + V[i, R0 + 3] * X[i, 6] + V[i, R0 + 6] * X[i, 9],
            V[i, R0] * X[i, 4] + V[i, R0 + 3] * X[i, 7] + V[i, R0 + 6] * X[i, 10],
            V[i, R0] * X[i, 5] + V[i, R0 + 3] * X[i, 8] + V[i, R0 + 6] * X[i, 11],
            V[i, R0 + 1] * X[i, 3] + V[i, R0 + 4] * X[i, 6] + V[i, R0 + 7] * X[i, 9],
            V[i, R0 + 1] * X[i, 4] + V[i, R0 + 4] * X[i, 7] + V[i, R0 + 7] * X[i, 10],
            V[i, R0 + 1] * X[i, 5] + V[i, R0 + 4] * X[i, 8] + V[i, R0 + 7] * X[i, 11],
            V[i, R0 + 2] * X[i, 3] + V[i, R0 + 5] * X[i, 6] + V[i, R0 + 8] * X[i, 9],
            V[i, R0 + 2] * X[i, 4] + V[i, R0 + 5] * X[i, 7] + V[i, R0 + 8] * X[i, 10],
            V[i, R0 + 2] * X[i, 5] + V[i, R0 + 5] * X[i, 8] + V[i, R0 + 8] * X[i, 11])  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _turn_in_series_range(m):
    """Whether the rotation m (row-major) is below 0.05 rad, where :func:`_log_series` holds: its
    sin(angle)^2 = |vee(m - m^T) / 2|^2 below 0.0025 and its trace above 1 (the angle below 90 deg, so
    that it is asin of that sine)."""
    w0, w1, w2 = 0.5 * (m[7] - m[5]), 0.5 * (m[2] - m[6]), 0.5 * (m[3] - m[1])
    return w0 * w0 + w1 * w1 + w2 * w2 < 0.0025 and m[0] + m[4] + m[8] > 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _log_series(m):
    """log(m) for a rotation m (row-major) below 0.05 rad: vee(m - m^T) / 2 = sin(angle) n scaled by
    asin(s) / s, its series in s to s^6 (truncation below 4e-13, relative). No calls or divisions."""
    w0, w1, w2 = 0.5 * (m[7] - m[5]), 0.5 * (m[2] - m[6]), 0.5 * (m[3] - m[1])
    s2 = w0 * w0 + w1 * w1 + w2 * w2
    k = 1.0 + s2 * (1.0 / 6.0 + s2 * (3.0 / 40.0 + s2 * (5.0 / 112.0)))
    return k * w0, k * w1, k * w2


@njit(cache=True, error_model="numpy", inline="always")
def _imu_readings(V, c, X, Y, stamp, i, t, g, Z, w0, w1, w2):
    """Vehicle i's IMU sample at t from the interval's rotation vector w (log R0^T R1): the interval
    means (see the module docstring) plus bias and noise (the sample's normals Z[:, i]: the bias walks
    first, then the white noise); then the anchor moves to now. No calls and no divisions but one."""
    dt = t - V[i, _V_T]
    inv_dt = 1.0 / dt
    sq = math.sqrt(dt)
    inv_sq = 1.0 / sq
    R0 = _V_R
    u0 = X[i, 3] * X[i, 12] + X[i, 4] * X[i, 13] + X[i, 5] * X[i, 14]  # inertial velocity now: R nu
    u1 = X[i, 6] * X[i, 12] + X[i, 7] * X[i, 13] + X[i, 8] * X[i, 14]
    u2 = X[i, 9] * X[i, 12] + X[i, 10] * X[i, 13] + X[i, 11] * X[i, 14]
    d0, d1, d2 = u0 - V[i, _V_V], u1 - V[i, _V_V + 1], u2 - V[i, _V_V + 2] - g * dt
    B = _V_BIAS
    gw, aw, gn, an = c[_C_GYRO_W] * sq, c[_C_ACC_W] * sq, c[_C_GYRO_N] * inv_sq, c[_C_ACC_N] * inv_sq
    b0, b1, b2 = V[i, B] + gw * Z[0, i], V[i, B + 1] + gw * Z[1, i], V[i, B + 2] + gw * Z[2, i]
    b3, b4, b5 = V[i, B + 3] + aw * Z[3, i], V[i, B + 4] + aw * Z[4, i], V[i, B + 5] + aw * Z[5, i]
    V[i, B], V[i, B + 1], V[i, B + 2], V[i, B + 3], V[i, B + 4], V[i, B + 5] = b0, b1, b2, b3, b4, b5
    Y[i, GYRO] = w0 * inv_dt + b0 + gn * Z[6, i]
    Y[i, GYRO + 1] = w1 * inv_dt + b1 + gn * Z[7, i]
    Y[i, GYRO + 2] = w2 * inv_dt + b2 + gn * Z[8, i]
    Y[i, ACCEL] = (V[i, R0] * d0 + V[i, R0 + 3] * d1 + V[i, R0 + 6] * d2) * inv_dt + b3 + an * Z[9, i]  # R0^T dv / dt
    Y[i, ACCEL + 1] = (V[i, R0 + 1] * d0 + V[i, R0 + 4] * d1 + V[i, R0 + 7] * d2) * inv_dt + b4 + an * Z[10, i]
    Y[i, ACCEL + 2] = (V[i, R0 + 2] * d0 + V[i, R0 + 5] * d1 + V[i, R0 + 8] * d2) * inv_dt + b5 + an * Z[11, i]
    for q in range(9):  # the anchor moves to now
        V[i, R0 + q] = X[i, 3 + q]
    V[i, _V_V], V[i, _V_V + 1], V[i, _V_V + 2] = u0, u1, u2
    V[i, _V_T] = t
    stamp[i, IMU_SLOT] = t


@njit(cache=True, error_model="numpy")
def _sample_imus(V, c, X, Y, stamp, t, g, fresh, Z):
    """The IMU samples of the vehicles whose IMU is due (``fresh``) at their times t, vehicle by
    vehicle: the log by its series inside its range (the rule), by :func:`auv_gym.so3.log3` beyond."""
    M, out = np.empty((3, 3)), np.empty(3)
    for i in range(X.shape[0]):
        if fresh[i, IMU_SLOT]:
            m = _imu_turn(V, X, i)
            if _turn_in_series_range(m):
                w0, w1, w2 = _log_series(m)
            else:
                for a in range(3):
                    for b in range(3):
                        M[a, b] = m[3 * a + b]
                log3(M, out)
                w0, w1, w2 = out[0], out[1], out[2]
            _imu_readings(V, c, X, Y, stamp, i, t[i], g, Z, w0, w1, w2)


@njit(cache=True, error_model="numpy", inline="always")
def _anchor(V, X, i, t, v):
    for k in range(9):
        V[i, _V_R + k] = X[i, 3 + k]
    for k in range(3):
        V[i, _V_V + k] = v[k]
    V[i, _V_T] = t


@njit(cache=True, error_model="numpy")
def _sample(V, S, c, outages, t, X, Y, fresh, stamp, Z, raw):
    """Every vehicle's sensors at its episode time t[i] with its true state X[i] (N, 18): readings
    into Y (N, 16), fresh[i, slot] = 1 for a new reading, its time into stamp (the ping time for a
    fix). Z (12, N) and raw (12, N) uint64 are scratch: the IMU's normals, drawn first for every
    vehicle whose IMU samples now (in one pass that vectorises across vehicles when all do, as at
    every step of an env whose sim_dt is the IMU's period; vehicle by vehicle otherwise, the same
    numbers)."""
    n = X.shape[0]
    g = c[_C_G]
    v = np.empty(3)
    every = True
    for i in range(n):
        ti = t[i]
        for s in range(_SLOTS):
            fresh[i, s] = 0
        if V[i, _V_STARTED] == 0.0:  # the first call of an episode anchors the IMU
            for a in range(3):
                v[a] = X[i, 3 + 3 * a] * X[i, 12] + X[i, 4 + 3 * a] * X[i, 13] + X[i, 5 + 3 * a] * X[i, 14]
            _anchor(V, X, i, ti, v)
            V[i, _V_STARTED] = 1.0
            for s in range(_SLOTS):  # due times are relative to this first call
                V[i, _V_DUE + s] += ti
        if c[_C_RATE] > 0 and _due(V, i, IMU_SLOT, ti, c[_C_RATE]) and ti > V[i, _V_T]:
            fresh[i, IMU_SLOT] = 1
        else:
            every = False
    if every:
        fill_normals(S[IMU_SLOT], Z, raw)
    else:
        for i in range(n):
            if fresh[i, IMU_SLOT]:
                _imu_normals_one(S, i, Z, raw)
    _sample_imus(V, c, X, Y, stamp, t, g, fresh, Z)
    for i in range(n):
        ti = t[i]
        rate = c[_C_RATE + DVL_SLOT]
        if rate > 0 and _due(V, i, DVL_SLOT, ti, rate):
            u = _uniform(S, DVL_SLOT, i)  # the lock chain's draw, then the noise: fixed counts per sample
            z0, z1, z2 = _normal(S, DVL_SLOT, i), _normal(S, DVL_SLOT, i), _normal(S, DVL_SLOT, i)
            if V[i, _V_LOCK] > 0:
                if u < 1.0 / (rate * c[_C_DVL_LOCK]):
                    V[i, _V_LOCK] = 0.0
            elif c[_C_DVL_DROP] <= 0 or u < 1.0 / (rate * c[_C_DVL_DROP]):
                V[i, _V_LOCK] = 1.0
            if V[i, _V_LOCK] > 0 and not _in_outage(outages, ti):
                sd = c[_C_DVL_N]
                Y[i, DVL_VEL], Y[i, DVL_VEL + 1], Y[i, DVL_VEL + 2] = (X[i, 12] + sd * z0, X[i, 13] + sd * z1,
                                                                       X[i, 14] + sd * z2)  # fmt: skip
                fresh[i, DVL_SLOT] = 1
                stamp[i, DVL_SLOT] = ti
        rate = c[_C_RATE + DEPTH_SLOT]
        if rate > 0 and _due(V, i, DEPTH_SLOT, ti, rate):
            Y[i, DEPTH_AT] = X[i, 2] + c[_C_DEPTH_N] * _normal(S, DEPTH_SLOT, i)
            fresh[i, DEPTH_SLOT] = 1
            stamp[i, DEPTH_SLOT] = ti
        rate = c[_C_RATE + FIX_SLOT]
        if rate > 0:
            if V[i, _V_PENDING] > 0 and ti >= V[i, _V_FIX_T] + c[_C_FIX_LAT] - 1e-9:
                for a in range(3):
                    Y[i, FIX_POS + a] = V[i, _V_FIX + a]
                fresh[i, FIX_SLOT] = 1
                stamp[i, FIX_SLOT] = V[i, _V_FIX_T]
                V[i, _V_PENDING] = 0.0
            if _due(V, i, FIX_SLOT, ti, rate):
                u = _uniform(S, FIX_SLOT, i)
                sd = c[_C_FIX_OUT] if u < c[_C_FIX_P] else c[_C_FIX_N]
                for a in range(3):
                    V[i, _V_FIX + a] = X[i, a] + sd * _normal(S, FIX_SLOT, i)
                V[i, _V_FIX_T] = ti
                V[i, _V_PENDING] = 1.0
                if c[_C_FIX_LAT] <= 1e-12:  # no latency: delivered at once
                    for a in range(3):
                        Y[i, FIX_POS + a] = V[i, _V_FIX + a]
                    fresh[i, FIX_SLOT] = 1
                    stamp[i, FIX_SLOT] = ti
                    V[i, _V_PENDING] = 0.0
        rate = c[_C_RATE + MAG_SLOT]
        if rate > 0 and _due(V, i, MAG_SLOT, ti, rate):
            sd = c[_C_MAG_N]
            for a in range(3):  # R^T m
                m = X[i, 3 + a] * c[_C_MAG_M] + X[i, 6 + a] * c[_C_MAG_M + 1] + X[i, 9 + a] * c[_C_MAG_M + 2]
                Y[i, MAG_AT + a] = m + sd * _normal(S, MAG_SLOT, i)
            fresh[i, MAG_SLOT] = 1
            stamp[i, MAG_SLOT] = ti


@njit(cache=True, error_model="numpy")
def _initial_errors(S, c0, index, out):
    """Vehicle index[j]'s initial estimation error into out[j] (9,): rotation (tilt, tilt, heading
    about e3), velocity, position, each sd c0[k] times a normal of its initial stream."""
    for j in range(index.shape[0]):
        for k in range(9):
            out[j, k] = c0[k] * _normal(S, _INIT_STREAM, index[j])


class SensorSuite:
    """The sensors of N vehicles, sampled together.

    Args:
        config: a :class:`Sensors`.
        num_envs: N.
        clock_dt: the step (s) of the clock that drives :meth:`sample` (the simulator's sim_dt);
            every sensor's rate must be at most 1 / clock_dt.

    After :meth:`sample`, :attr:`readings` (N, 16) holds each vehicle's latest readings (gyro 0:3
    rad/s, accelerometer 3:6 m/s^2, DVL 6:9 m/s, depth 9 m, fix 10:13 m, magnetometer 13:16),
    :attr:`fresh` (N, 5) uint8 marks the slots (IMU, DVL, depth, fix, magnetometer) read at this
    call, :attr:`stamps` (N, 5) their times (a fix's: its ping). :attr:`biases` (N, 6) are the IMU's
    true biases (gyro, accelerometer), :attr:`dvl_lock` (N,) whether each DVL holds bottom lock.
    """

    def __init__(self, config: Sensors, num_envs: int, clock_dt: float):
        if not isinstance(config, Sensors):
            raise ValueError(f"config must be an auv_gym.sensors.Sensors, got {config!r}")
        self.config, self.n = config, positive_int(num_envs, "num_envs")
        self.clock_dt = positive_number(clock_dt, "clock_dt", "s")
        for part in _PARTS:
            sensor = getattr(config, part)
            if sensor is not None and sensor.rate > (1.0 + 1e-9) / self.clock_dt:
                raise ValueError(f"Sensors.{part}.rate = {sensor.rate:g} Hz is above the clock's 1 / clock_dt = "
                                 f"{1.0 / self.clock_dt:g} Hz: at most one sample per clock step")  # fmt: skip
        self._c = self._constants()
        dvl = config.dvl
        self._outages = np.asarray(dvl.outages if dvl is not None and dvl.outages else np.zeros((0, 2)), float)
        self._outages = self._outages.reshape(-1, 2)
        self._V = np.zeros((self.n, _V_SIZE))
        self._S = np.zeros((len(STREAMS), 4, self.n), np.uint64)  # stream, state word, vehicle
        self._Z, self._raw = np.zeros((12, self.n)), np.zeros((12, self.n), np.uint64)
        self.readings = np.zeros((self.n, READINGS_SIZE))
        self.fresh = np.zeros((self.n, _SLOTS), np.uint8)
        self.stamps = np.zeros((self.n, _SLOTS))
        u = config.initial
        self._initial_sd = np.array([u.tilt, u.tilt, u.heading] + [u.velocity] * 3 + [u.position] * 3)

    def _constants(self) -> np.ndarray:
        c, cfg = np.zeros(_C_SIZE), self.config
        c[_C_RATE : _C_RATE + _SLOTS] = cfg.rates()
        if cfg.imu is not None:
            m = cfg.imu
            c[_C_GYRO_N : _C_ACC_W + 1] = (m.gyro_noise, m.accel_noise, m.gyro_bias, m.accel_bias, m.gyro_bias_walk,
                                           m.accel_bias_walk)  # fmt: skip
        if cfg.dvl is not None:
            c[_C_DVL_N], c[_C_DVL_LOCK], c[_C_DVL_DROP] = cfg.dvl.noise, cfg.dvl.mean_lock, cfg.dvl.mean_dropout
        if cfg.depth is not None:
            c[_C_DEPTH_N] = cfg.depth.noise
        if cfg.fix is not None:
            f = cfg.fix
            c[_C_FIX_N], c[_C_FIX_LAT], c[_C_FIX_P], c[_C_FIX_OUT] = (f.noise, f.latency, f.outlier_probability,
                                                                      f.outlier_noise)  # fmt: skip
        if cfg.magnetometer is not None:
            c[_C_MAG_N] = cfg.magnetometer.noise
            c[_C_MAG_M : _C_MAG_M + 3] = cfg.magnetometer.field
        c[_C_G] = cfg.gravity
        return c

    # ------------------------------------------------------------------ reset

    def reset(self, index: int, rng: np.random.Generator) -> None:
        """Start vehicle ``index``'s episode, its streams seeded with :data:`SEED_WORDS` raw 64-bit
        outputs of ``rng``'s bit generator (the env's np_random)."""
        self.reset_vehicles(np.array([index]), rng.bit_generator.random_raw(SEED_WORDS)[None])

    def reset_vehicles(self, index, words, X_true=None, t: float = 0.0) -> None:
        """Start the episodes of the vehicles ``index`` (k,), vehicle index[j]'s streams seeded with
        ``words[j]`` (k, :data:`SEED_WORDS`) uint64, in :data:`STREAMS` order: each vehicle's draws are
        :meth:`reset`'s for the same words.

        With ``X_true`` (k, 18), their true states now, each vehicle's clock starts at episode time
        ``t`` (s) at once, the IMU anchored on that state: what a vector env needs when it restarts
        some vehicles between physics steps. Without it, each vehicle's next :meth:`sample` call
        starts its clock (call it at t = 0 with the initial state)."""
        index = np.atleast_1d(np.asarray(index, dtype=np.int64))
        words = np.ascontiguousarray(words, dtype=np.uint64)
        if words.shape != (index.shape[0], SEED_WORDS):
            raise ValueError(f"words must have shape ({index.shape[0]}, {SEED_WORDS}), got {words.shape}")
        if index.size and (index.min() < 0 or index.max() >= self.n):
            raise ValueError(f"index must hold vehicle numbers in [0, {self.n}), got {index.tolist()}")
        if X_true is not None:
            X_true = real_array(X_true, "X_true", (index.shape[0], 18))
            if not (isinstance(t, int | float) and math.isfinite(t)):
                raise ValueError(f"t must be a finite episode time (s), got {t!r}")
        _reset_vehicles(self._V, self._S, self._c, words, index)
        self.readings[index], self.fresh[index], self.stamps[index] = 0.0, 0, 0.0  # nothing left of the last episode
        if X_true is not None:
            R = X_true[:, 3:12].reshape(-1, 3, 3)
            self._V[index, _V_R : _V_R + 9] = X_true[:, 3:12]
            self._V[index, _V_V : _V_V + 3] = np.einsum("nij,nj->ni", R, X_true[:, 12:15])
            self._V[index, _V_T] = t
            self._V[index, _V_DUE : _V_DUE + _SLOTS] += t
            self._V[index, _V_STARTED] = 1.0

    def initial_errors(self, index) -> np.ndarray:
        """Draws of the initial estimation error of the vehicles ``index`` (k, 9): rotation vector
        (world frame: roll/pitch sd ``tilt``, e3 sd ``heading``), velocity, position, from each
        vehicle's initial stream (:class:`InitialUncertainty`). Call after :meth:`reset_vehicles`;
        :meth:`auv_gym.estimator.Estimator.reset` turns them into an estimate."""
        index = np.atleast_1d(np.asarray(index, dtype=np.int64))
        out = np.empty((index.shape[0], 9))
        _initial_errors(self._S, self._initial_sd, index, out)
        return out

    # ------------------------------------------------------------------ sampling

    def sample(self, t, X) -> None:
        """Sample every vehicle's due sensors at its episode time ``t`` ((N,) or a number, s) from
        its true packed state ``X`` (N, 18), laid out as :attr:`auv_gym.simulator.Simulator.state_array`.
        Call at every clock instant, t = 0 first (the IMU anchors there)."""
        if X.__class__ is not np.ndarray or X.shape != (self.n, 18) or X.dtype != np.float64:
            X = real_array(X, "X", (self.n, 18))
        X = read_only(X)  # as the envs pass it (Simulator.state_array): one compiled signature
        if t.__class__ is not np.ndarray or t.shape != (self.n,) or t.dtype != np.float64 or not t.flags.c_contiguous:
            t = np.array(np.broadcast_to(np.asarray(t, dtype=np.float64), (self.n,)))  # writable, as the envs' clocks
        if not np.isfinite(t).all():
            raise ValueError("t must be finite episode times (s)")
        _sample(*self.kernel_parts(), t, X, self.readings, self.fresh, self.stamps, self._Z, self._raw)

    def kernel_parts(self) -> tuple:
        """The suite's arrays as :func:`_sample` takes them before the clock (for a compiled caller of its
        own, which also passes :attr:`readings`, :attr:`fresh`, :attr:`stamps` and the scratch ``_Z``,
        ``_raw``)."""
        return self._V, self._S, self._c, self._outages

    @property
    def biases(self) -> np.ndarray:
        """The IMU's true biases (N, 6): gyro (rad/s), accelerometer (m/s^2) (a copy)."""
        return self._V[:, _V_BIAS : _V_BIAS + 6].copy()

    @property
    def dvl_lock(self) -> np.ndarray:
        """Whether each vehicle's DVL holds bottom lock by its Markov chain (N,) bool (outages aside)."""
        return self._V[:, _V_LOCK] > 0
