"""Disturbances, model mismatch, sensor noise and actuator dynamics: the world beyond the thesis.

The thesis assumes a perfectly known vehicle in still water and leaves bounded, time-varying
disturbances to future work (Chapter 11). Each part here is optional and composable; all are off by
default. Baseline controllers keep the *nominal* model: only the simulated vehicle changes. Where
each preset's ranges come from is in docs/disturbances.md.

Parts (see each dataclass): :class:`Current`, :class:`ExternalDisturbance`, :class:`ModelMismatch`
(inertia, drag, trim, centre of buoyancy), :class:`SensorNoise`, :class:`Actuators`,
:class:`ThrusterFault` (one thruster fails or weakens; thruster actions only), bundled by
:class:`Disturbances`. Presets (:data:`PRESETS`):

- ``"nominal"``: the thesis' world; identical, to the last bit, to passing no disturbances.
- ``"ocean"``: a realistic mix of everything (the *evaluation* distribution).
- ``"ocean-train"``: the same parts, milder (the *training* distribution), so agents can be trained
  on one distribution and evaluated on a harder, partly unseen one.
- ``"thruster-failure"``: the nominal world in which one thruster, drawn per episode, fails completely
  at a time drawn in [1, 6] s (:class:`ThrusterFault`'s defaults; thruster actions only).
- ``"sensors"``: the nominal world with the navigation sensors (:class:`auv_gym.sensors.Sensors`,
  every default) that ``observation="estimated"`` reads; ``"ocean-sensors"``: ``"ocean"`` with them.
  The sensors part changes nothing in the world itself (the physics and ``SensorNoise`` are those of
  the world without it), so with ``observation="true"`` these worlds are ``"nominal"`` and
  ``"ocean"`` bit for bit; ``"ocean"`` keeps no sensors, so its published numbers stay reproducible.

:func:`scaled` multiplies every range of a world by a severity (0: nominal, 1: the preset, 2: twice
every range), for robustness curves.

Random numbers. Every vehicle draws from its own two streams (xoshiro256++, Blackman & Vigna,
"Scrambled linear pseudorandom number generators", ACM TOMS 2021): a *world* stream (the episode's
draws, then the current's and the external disturbance's noise at each step) and a *sensor* stream.
Both are seeded afresh at every reset with 512 bits drawn from the env's ``np_random``, after the
initial errors. So a vehicle's episode depends only on its env's seed: not on N, not on its
neighbours, not on steps taken after the episode ended (the vector env's ignored autoreset step
draws from the finished episode's streams, which the reset then replaces), and turning sensor noise
on or off leaves the world's draws unchanged. Normals come from the 256-layer ziggurat of Marsaglia &
Tsang (2000), the algorithm of numpy's ``standard_normal``. The per-step path draws for all vehicles
at once in compiled code, vectorised across vehicles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numba import njit, uint64

from . import so3
from .params import P_B as P_BUOYANCY
from .params import P_DRAG, P_J, P_JINV, P_LDRAG, P_M, P_MINV, P_RCB, P_W, VehicleParams
from .validation import nonnegative_number, positive_number


def _check_nonneg(obj, *names):
    for name in names:
        object.__setattr__(obj, name, nonnegative_number(getattr(obj, name), f"{type(obj).__name__}.{name}"))


def _check_relative(obj, *names):
    """Relative ranges r in [0, 1): a factor 1 + U(-r, r) stays positive."""
    for name in names:
        if getattr(obj, name) >= 1:
            raise ValueError(f"{type(obj).__name__}.{name} must be in [0, 1) (a relative range), "
                             f"got {getattr(obj, name)!r}")  # fmt: skip


# --------------------------------------------------------------------------- the parts


@dataclass(frozen=True)
class Current:
    """Inertial water velocity: a mean drawn per episode plus first-order Gauss-Markov variation
    (Fossen 2011, Sec. 8.3).

    The mean's horizontal direction is uniform, its speed uniform in [0, mean_speed] (m/s), its
    vertical component uniform in [-vertical, vertical]. Each control step the deviation d follows
    d <- d exp(-dt / tau) + sigma sqrt(1 - exp(-2 dt / tau)) xi (xi standard normal per axis, so sigma
    is the stationary standard deviation, m/s), and the total current is scaled back onto the ball
    |c| <= bound whenever it leaves it. Ranges (scaled by :func:`scaled`): mean_speed, vertical,
    sigma, bound; tau (s) is a time constant.
    """

    mean_speed: float = 0.2
    vertical: float = 0.02
    sigma: float = 0.03
    tau: float = 20.0
    bound: float = 0.35

    RANGES = ("mean_speed", "vertical", "sigma", "bound")

    def __post_init__(self):
        _check_nonneg(self, *self.RANGES)
        object.__setattr__(self, "tau", positive_number(self.tau, "Current.tau", "s"))


@dataclass(frozen=True)
class ExternalDisturbance:
    """Bounded, time-varying body force and torque (phi_d, tau_d of docs/model.md).

    Per axis: a slow sinusoid (amplitude uniform in [0, amplitude], period uniform in
    [period_min, period_max] s, random phase) plus first-order filtered white noise (stationary std
    ``noise``, time constant ``tau`` s), the sum saturated at ``force_bound``. Force quantities in N;
    torque quantities are ``torque_ratio`` times them, in Nm. Ranges (scaled by :func:`scaled`):
    amplitude, noise, force_bound.
    """

    amplitude: float = 8.0
    noise: float = 3.0
    tau: float = 2.0
    period_min: float = 5.0
    period_max: float = 20.0
    force_bound: float = 15.0
    torque_ratio: float = 0.25

    RANGES = ("amplitude", "noise", "force_bound")

    @property
    def torque_bound(self) -> float:
        """Saturation of each torque axis (Nm)."""
        return self.force_bound * self.torque_ratio

    def __post_init__(self):
        _check_nonneg(self, *self.RANGES, "torque_ratio")
        for name in ("tau", "period_min", "period_max"):
            object.__setattr__(self, name, positive_number(getattr(self, name), f"ExternalDisturbance.{name}", "s"))
        if self.period_min > self.period_max:
            raise ValueError(f"ExternalDisturbance needs period_min <= period_max, got {self.period_min!r} > "
                             f"{self.period_max!r}")  # fmt: skip


@dataclass(frozen=True)
class ModelMismatch:
    """Per-episode perturbation of the simulated vehicle; each quantity uniform in [-r, r] (relative
    unless a unit is given), drawn independently:

    - ``mass``: the rigid-body (inertial) mass m. The vehicle stays trimmed: the weight follows the
      mass (W = m g) and the buoyancy with it, so W - B does not change (the trim does that).
    - ``added_mass``: the added mass M_A, per axis (a full matrix: one factor), and the added inertia J_A.
    - ``inertia``: the rigid-body inertia J_b, per axis (a full matrix: one factor).
    - ``drag``: each quadratic drag coefficient, and the linear one of the same axis by the same factor
      (the BlueROV2 Heavy's; ODIN has none).
    - ``trim``: the net buoyancy error, as a fraction of the nominal weight: W - B is the nominal
      W - B plus U(-trim, trim) W_nominal (N).
    - ``r_cb_offset``: the centre of buoyancy, metres per axis (absolute).

    All six are ranges (scaled by :func:`scaled`). Relative ranges must stay below 1 so that masses,
    inertias and drag keep their signs; the env checks at construction that the trim and mass ranges
    keep the buoyancy positive and |W - B| within the actuators' force limit.
    """

    mass: float = 0.05
    added_mass: float = 0.2
    inertia: float = 0.1
    drag: float = 0.3
    trim: float = 0.01
    r_cb_offset: float = 0.003

    RANGES = ("mass", "added_mass", "inertia", "drag", "trim", "r_cb_offset")

    def __post_init__(self):
        _check_nonneg(self, *self.RANGES)
        _check_relative(self, "mass", "added_mass", "inertia", "drag", "trim")

    def check(self, nominal: VehicleParams, force_limit: float) -> None:
        """Raise ``ValueError`` if a draw around ``nominal`` could make the buoyancy non-positive or
        |W - B| exceed ``force_limit`` (N; the weakest force axis, as the vehicle may be tilted)."""
        W, B = nominal.weight, nominal.buoyancy
        if B - (self.mass + self.trim) * W <= 0:
            raise ValueError(f"ModelMismatch: mass={self.mass:g} and trim={self.trim:g} can make the buoyancy "
                             f"non-positive ({B:g} - ({self.mass:g} + {self.trim:g}) x {W:g} N <= 0)")  # fmt: skip
        worst = abs(W - B) + self.trim * W
        if worst > force_limit:
            room = max(0.0, (force_limit - abs(W - B)) / W)
            raise ValueError(f"ModelMismatch.trim={self.trim:g} lets |W - B| reach {worst:.1f} N, over the actuator "
                             f"force limit {force_limit:g} N (the vehicle could not hold its depth); "
                             f"allowed: trim <= {room:.4g}")  # fmt: skip

    def sample(self, nominal: VehicleParams, rng: np.random.Generator) -> VehicleParams:
        """One perturbed copy of ``nominal``, drawn from ``rng`` as the envs draw from each vehicle's
        world stream (the same function: the copy's fields are the envs' draw for the same uniforms)."""
        rep, row = np.zeros(_R_SIZE), nominal.packed().copy()
        _draw_episode(rng.random(_EPISODE_UNIFORMS), _nominal_vector(nominal),
                      episode_constants(Disturbances(mismatch=self), 0.05), row, rep)  # fmt: skip

        def matrix(at):
            return rep[at : at + 9].reshape(3, 3)

        return nominal.replace(mass=rep[0], weight=rep[1], buoyancy=rep[2], r_cb=rep[_R_RCB : _R_RCB + 3],
                               added_mass=matrix(_R_MA), inertia=matrix(_R_JB), added_inertia=matrix(_R_JA),
                               drag=rep[_R_DRAG : _R_DRAG + 6])  # fmt: skip


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian noise on the observation (the info's errors stay true). Standard deviations:
    position error ``position`` (m), attitude error ``attitude`` (rad, applied as Q exp(hat(n)), so Q
    stays a rotation), ``velocity`` (m/s), ``angular_velocity`` (rad/s), gravity direction ``gravity``
    (renormalised). Reference terms and the phase are exact (the reference is known). All five are
    ranges (scaled by :func:`scaled`); noisy entries are kept inside the observation space."""

    position: float = 0.02
    attitude: float = 0.01
    velocity: float = 0.01
    angular_velocity: float = 0.005
    gravity: float = 0.005

    RANGES = ("position", "attitude", "velocity", "angular_velocity", "gravity")

    def __post_init__(self):
        _check_nonneg(self, *self.RANGES)


@dataclass(frozen=True)
class Actuators:
    """Thrusters: first-order lag (time constant ``tau`` s; 0 = instantaneous) and per-axis
    saturation ``limits`` (3 force limits in N then 3 torque limits in Nm; None = the env's limits).
    ``tau`` is a range (scaled by :func:`scaled`); the limits are not."""

    tau: float = 0.15
    limits: tuple | None = None

    RANGES = ("tau",)

    def __post_init__(self):
        _check_nonneg(self, "tau")
        if self.limits is not None:
            try:
                lim = np.asarray(self.limits, dtype=float)
            except (TypeError, ValueError):
                lim = None
            if lim is None or lim.shape != (6,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
                raise ValueError(
                    f"Actuators.limits must be 6 finite numbers > 0 (N, N, N, Nm, Nm, Nm), got {self.limits!r}"
                )
            object.__setattr__(self, "limits", tuple(lim.tolist()))


@dataclass(frozen=True)
class ThrusterFault:
    """One thruster fails (``loss=1``: zero thrust) or weakens (it keeps ``1 - loss`` of its thrust) at a
    random time, once per episode (``action_mode="thrusters"`` only: a wrench action has no thrusters).

    Attributes:
        thruster: the thruster's index (0-based), or None: one drawn uniformly per episode.
        loss: the fraction of its thrust it loses, in (0, 1]; a range (scaled by :func:`scaled`, which
            must keep it at most 1).
        onset_min, onset_max: the failure's time (s) is uniform in [onset_min, onset_max] (equal: fixed).

    Each vehicle's draw (thruster and onset) comes from a stream of its own, seeded from the same 512
    bits of its env's generator as the world and sensor streams, so turning the fault on leaves every
    other draw unchanged; ``info["disturbance"]["thruster_failure"]`` reports it.
    """

    thruster: int | None = None
    loss: float = 1.0
    onset_min: float = 1.0
    onset_max: float = 6.0

    RANGES = ("loss",)

    def __post_init__(self):
        t = self.thruster
        if t is not None and (isinstance(t, bool) or not isinstance(t, int | np.integer) or t < 0):
            raise ValueError(f"ThrusterFault.thruster must be an integer >= 0 or None (drawn), got {t!r}")
        if t is not None:
            object.__setattr__(self, "thruster", int(t))
        loss = nonnegative_number(self.loss, "ThrusterFault.loss")
        if not 0 < loss <= 1:
            raise ValueError(f"ThrusterFault.loss must be in (0, 1] (1: the thruster fails), got {self.loss!r}")
        object.__setattr__(self, "loss", loss)
        _check_nonneg(self, "onset_min", "onset_max")
        if self.onset_min > self.onset_max:
            raise ValueError(f"ThrusterFault needs onset_min <= onset_max, got {self.onset_min!r} > "
                             f"{self.onset_max!r}")  # fmt: skip


_PART_TYPES = {"current": Current, "external": ExternalDisturbance, "mismatch": ModelMismatch,
               "sensor_noise": SensorNoise, "actuators": Actuators, "thruster_failure": ThrusterFault}  # fmt: skip


@dataclass(frozen=True)
class Disturbances:
    """The composable bundle; each part None (off) or its dataclass. ``name`` and ``severity`` (the
    factor :func:`scaled` applied to the named world's ranges) describe it and do not compare.

    ``sensors`` (an :class:`auv_gym.sensors.Sensors`, a dict of its fields, or None) are the
    navigation sensors an env with ``observation="estimated"`` reads; they are not a disturbance of
    the world (not counted by :attr:`active`, not scaled by :func:`scaled`), and an env with
    ``observation="true"`` ignores them."""

    current: Current | None = None
    external: ExternalDisturbance | None = None
    mismatch: ModelMismatch | None = None
    sensor_noise: SensorNoise | None = None
    actuators: Actuators | None = None
    name: str = field(default="custom", compare=False)
    severity: float = field(default=1.0, compare=False)
    thruster_failure: ThrusterFault | None = None
    sensors: object = None  # (last: the parts before name keep their positions)

    def __post_init__(self):
        for part, cls in _PART_TYPES.items():
            value = getattr(self, part)
            if value is not None and not isinstance(value, cls):
                raise ValueError(f"disturbances part {part!r} must be an auv_gym.disturbances.{cls.__name__} or "
                                 f"None, got {type(value).__name__} {value!r}; e.g. {part}={cls.__name__}("
                                 f"{cls.RANGES[0]}=...)")  # fmt: skip
        if self.sensors is None:
            return
        from .sensors import Sensors  # (a late import: auv_gym.sensors draws with this module's streams)

        if isinstance(self.sensors, dict):
            object.__setattr__(self, "sensors", Sensors(**self.sensors))
        if not isinstance(self.sensors, Sensors):
            raise ValueError(f"disturbances part 'sensors' must be an auv_gym.sensors.Sensors, a dict of its fields "
                             f"or None, got {type(self.sensors).__name__} {self.sensors!r}")  # fmt: skip

    @property
    def active(self) -> bool:
        """Whether any part of the world is on (the ``sensors`` part is not one)."""
        return any(getattr(self, part) is not None for part in _PART_TYPES)


PRESETS = {
    "nominal": Disturbances(name="nominal"),
    "ocean": Disturbances(Current(), ExternalDisturbance(), ModelMismatch(), SensorNoise(), Actuators(), "ocean"),
    "ocean-train": Disturbances(
        Current(mean_speed=0.12, sigma=0.02, bound=0.25),
        ExternalDisturbance(amplitude=5.0, noise=2.0, force_bound=10.0),
        ModelMismatch(mass=0.03, added_mass=0.1, inertia=0.05, drag=0.15, trim=0.005, r_cb_offset=0.002),
        SensorNoise(position=0.01, attitude=0.005, velocity=0.005, angular_velocity=0.003, gravity=0.003),
        Actuators(tau=0.1),
        "ocean-train",
    ),
    "thruster-failure": Disturbances(thruster_failure=ThrusterFault(), name="thruster-failure"),
}
"""The named worlds; docs/disturbances.md gives the source of every range. ``"sensors"`` and
``"ocean-sensors"`` are added at the end of this module (:class:`auv_gym.sensors.Sensors` draws with
this module's streams)."""


def resolve(disturbances) -> Disturbances | None:
    """A :class:`Disturbances` (or None when nothing is active) from a preset name, a
    ``Disturbances``, a dict of part overrides on top of ``"ocean"`` (``{"current": None}`` turns a
    part off; each value a part's dataclass or None; e.g. ``{"thruster_failure": ThrusterFault(loss=0.5)}``),
    or None."""
    d = _resolve_all(disturbances)
    return d if d is not None and d.active else None


def sensors_of(disturbances):
    """The ``sensors`` part (an :class:`auv_gym.sensors.Sensors`, or None) of ``disturbances``, given
    as :func:`resolve` takes it (a dict of parts is on top of ``"ocean"``, which has none)."""
    d = _resolve_all(disturbances)
    return None if d is None else d.sensors


def _resolve_all(disturbances) -> Disturbances | None:
    """:func:`resolve`, keeping a world with nothing active (its sensors)."""
    if disturbances is None:
        return None
    if isinstance(disturbances, str):
        if disturbances not in PRESETS:
            raise ValueError(f"unknown disturbances preset {disturbances!r}; choose one of {sorted(PRESETS)}")
        d = PRESETS[disturbances]
    elif isinstance(disturbances, Disturbances):
        d = disturbances
    elif isinstance(disturbances, dict):
        unknown = sorted(set(disturbances) - set(_PART_TYPES) - {"sensors"}, key=str)
        if unknown:
            raise ValueError(f"disturbances: unknown parts {unknown}; allowed {sorted([*_PART_TYPES, 'sensors'])}")
        d = replace(PRESETS["ocean"], name="custom", **disturbances)
    else:
        raise ValueError(f"disturbances must be None, a preset name, a dict or a Disturbances, got {disturbances!r}")
    return d


def scaled(disturbances, severity) -> Disturbances | None:
    """``disturbances`` (a preset name, a ``Disturbances``, a dict of parts, or None) with every range
    multiplied by ``severity`` (a finite number >= 0; see each part's docstring for its ranges: time
    constants other than the thrusters' lag, periods, ratios and saturation limits are not ranges).

    A part whose ranges all become zero is dropped, so severity 0 is the nominal world, bit for bit
    (for the presets; a custom ``Actuators.limits`` stays). Severity 1 returns the world unchanged.
    Raises ``ValueError`` naming ``severity`` if a scaled range leaves its allowed interval."""
    s = nonnegative_number(severity, "severity")
    d = resolve(disturbances)
    if d is None or s == 1.0:
        return d
    parts = {}
    for part in _PART_TYPES:
        value = getattr(d, part)
        if value is None:
            continue
        changes = {name: getattr(value, name) * s for name in value.RANGES}
        if all(v == 0 for v in changes.values()) and not (part == "actuators" and value.limits is not None):
            continue
        try:
            parts[part] = replace(value, **changes)
        except ValueError as exc:
            raise ValueError(f"severity={s:g} scales {d.name!r} out of range: {exc}") from None
    return Disturbances(**parts, sensors=d.sensors, name=d.name, severity=d.severity * s)


# --------------------------------------------------------------------------- random streams (compiled)

_U1, _U8, _U9, _U11, _U17 = uint64(1), uint64(8), uint64(9), uint64(11), uint64(17)
_LOW8 = uint64(0xFF)
_LOW52 = uint64(0x000FFFFFFFFFFFFF)
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2^-53


def _ziggurat_tables():
    """The 256-layer ziggurat of Marsaglia & Tsang (2000) for 52-bit magnitudes, as numpy builds it:
    layer edges x_i (wi = x_i / 2^52), acceptance thresholds ki, densities fi = exp(-x_i^2 / 2)."""
    r, v, m1 = 3.6541528853610088, 0.00492867323399, 2.0**52
    ki, wi, fi = np.zeros(256, np.uint64), np.zeros(256), np.zeros(256)
    dn = tn = r
    q = v / math.exp(-0.5 * dn * dn)
    ki[0], ki[1] = np.uint64((dn / q) * m1), 0
    wi[0], wi[255] = q / m1, dn / m1
    fi[0], fi[255] = 1.0, math.exp(-0.5 * dn * dn)
    for i in range(254, 0, -1):
        dn = math.sqrt(-2.0 * math.log(v / dn + math.exp(-0.5 * dn * dn)))
        ki[i + 1] = np.uint64((dn / tn) * m1)
        tn = dn
        fi[i] = math.exp(-0.5 * dn * dn)
        wi[i] = dn / m1
    return ki, wi, fi, r


_ZIG_K, _ZIG_W, _ZIG_F, _ZIG_R = _ziggurat_tables()
_ZIG_INV_R = 1.0 / _ZIG_R


@njit(cache=True, inline="always")
def _rotl(x, k):
    return (x << uint64(k)) | (x >> uint64(64 - k))


@njit(cache=True, inline="always")
def _xoshiro(s0, s1, s2, s3):
    """One xoshiro256++ step: (output, new state)."""
    out = _rotl(s0 + s3, 23) + s0
    t = s1 << _U17
    s2 ^= s0
    s3 ^= s1
    s1 ^= s2
    s0 ^= s3
    s2 ^= t
    return out, s0, s1, s2, _rotl(s3, 45)


@njit(cache=True)
def _next_raw(S, i):
    """The next 64-bit output of stream i of the block S (4, n) (scalar)."""
    out, S[0, i], S[1, i], S[2, i], S[3, i] = _xoshiro(S[0, i], S[1, i], S[2, i], S[3, i])
    return out


@njit(cache=True)
def _next_double(S, i):
    return np.float64(_next_raw(S, i) >> _U11) * _TO_DOUBLE


@njit(cache=True, error_model="numpy")
def _finish_normal(S, i, r):
    """The ziggurat's slow path for a draw r that missed its layer's rectangle (about 1 in 100):
    numpy's wedge and tail tests, then fresh draws from stream i until one is accepted."""
    while True:
        idx = r & _LOW8
        rabs = (r >> _U9) & _LOW52
        x = np.float64(rabs) * _ZIG_W[idx]
        if (r >> _U8) & _U1:
            x = -x
        if rabs < _ZIG_K[idx]:
            return x
        if idx == 0:  # the tail beyond r: Marsaglia's exponential method
            while True:
                xx = -_ZIG_INV_R * math.log1p(-_next_double(S, i))
                yy = -math.log1p(-_next_double(S, i))
                if yy + yy > xx * xx:
                    return -(_ZIG_R + xx) if (rabs >> _U8) & _U1 else _ZIG_R + xx
        if (_ZIG_F[idx - 1] - _ZIG_F[idx]) * _next_double(S, i) + _ZIG_F[idx] < math.exp(-0.5 * x * x):
            return x
        r = _next_raw(S, i)


@njit(cache=True, error_model="numpy")
def fill_normals(S, out, raw):
    """Standard normals into ``out`` (M, n), row j then row j + 1, each entry from stream i of the
    block ``S`` (4, n) of xoshiro256++ states (advanced in place); ``raw`` (M, n) uint64 is scratch.

    Row by row, every stream draws one 64-bit number in a loop over streams that vectorises (the
    ziggurat's fast path: 99 % of draws); the rest are finished afterwards, stream by stream, with
    further draws from their own stream. A stream's numbers therefore depend on nothing but its state.
    """
    M, n = out.shape
    s0, s1, s2, s3 = S[0], S[1], S[2], S[3]
    missed = 0
    for j in range(M):
        o, rw = out[j], raw[j]
        for i in range(n):
            r, s0[i], s1[i], s2[i], s3[i] = _xoshiro(s0[i], s1[i], s2[i], s3[i])
            idx = r & _LOW8
            rabs = (r >> _U9) & _LOW52
            x = np.float64(rabs) * _ZIG_W[idx]
            x = -x if (r >> _U8) & _U1 else x
            hit = rabs < _ZIG_K[idx]
            o[i] = x if hit else np.nan
            rw[i] = r
            missed += not hit
    if missed:
        for j in range(M):
            for i in range(n):
                if out[j, i] != out[j, i]:
                    out[j, i] = _finish_normal(S, i, raw[j, i])


# --------------------------------------------------------------------------- episode draws

# Uniforms drawn from the world stream at each reset, whatever parts are on (so turning one part off
# leaves the others' draws unchanged): the mismatch's, the current's mean, the sinusoids.
_MISMATCH_UNIFORMS = 1 + 3 + 3 + 3 + 6 + 1 + 3  # mass, added mass, added inertia, inertia, drag, trim, r_cb
_CURRENT_UNIFORMS = 3  # heading, speed, vertical
_EXTERNAL_UNIFORMS = 18  # amplitude, period, phase per axis
_EPISODE_UNIFORMS = _MISMATCH_UNIFORMS + _CURRENT_UNIFORMS + _EXTERNAL_UNIFORMS
_STEP_NORMALS = 9  # world stream, per step: current (3), external noise (6)
_SENSOR_NORMALS = 15  # sensor stream, per observation: x, Q, v, omega, g (3 each, in that order)


# --------------------------------------------------------------------------- per-step kernels

# Rows of the world state block (rows, N), one column per vehicle.
_CUR, _MEAN, _NOISE, _SIN, _COS, _ROT_C, _ROT_S, _AMP, _EXT, _APPLIED = 0, 3, 6, 12, 18, 24, 30, 36, 42, 48
_WORLD_ROWS = 54
# Constants vector of the kernels.
(_C_CURRENT, _C_A, _C_S, _C_BOUND, _C_EXTERNAL, _C_AE, _C_SE, _C_EBOUND, _C_ACTUATORS, _C_LAG, _C_LIMITS) = (
    0, 1, 2, 3, 4, 5, 6, 12, 18, 19, 20)  # fmt: skip
_C_SIZE = 26


# The nominal vehicle as the episode draw reads it (:func:`_nominal_vector`): m, W, B, then the
# matrices M_A, J_b, J_A (row-major), drag, r_cb, the three 'given as a diagonal' flags, and the
# packed M, M^-1, J, J^-1 (copied when a draw leaves a matrix unchanged).
_N_MA, _N_JB, _N_JA, _N_DRAG, _N_RCB, _N_DIAG, _N_M, _N_MINV, _N_J, _N_JINV, _N_LDRAG, _N_SIZE = (
    3, 12, 21, 30, 36, 39, 42, 51, 60, 69, 78, 84)  # fmt: skip
# The episode constants (:func:`episode_constants`): which parts are on, their ranges, dt.
(_E_MISMATCH, _E_MASS, _E_ADDED, _E_INERTIA, _E_DRAG, _E_TRIM, _E_RCB, _E_CURRENT, _E_SPEED, _E_VERTICAL,
 _E_BOUND, _E_EXTERNAL, _E_AMPLITUDE, _E_PMIN, _E_PMAX, _E_RATIO, _E_DT, _E_SIZE) = range(18)  # fmt: skip
# What a vehicle's draw reports (:func:`_draw_episode`): m, W, B, trim, r_cb, M_A, J_b, J_A, drag,
# the current's mean, then amplitude, period and phase of the six sinusoids.
_R_RCB, _R_MA, _R_JB, _R_JA, _R_DRAG, _R_CURRENT, _R_AMP, _R_PERIOD, _R_PHASE, _R_SIZE = (
    4, 7, 16, 25, 34, 40, 43, 49, 55, 61)  # fmt: skip


def _nominal_vector(nominal: VehicleParams) -> np.ndarray:
    """The nominal quantities the mismatch perturbs, laid out for :func:`_draw_episode`."""
    v = np.zeros(_N_SIZE)
    v[0:3] = nominal.mass, nominal.weight, nominal.buoyancy
    for at, flag, name in ((_N_MA, 0, "added_mass"), (_N_JB, 1, "inertia"), (_N_JA, 2, "added_inertia")):
        a = np.asarray(getattr(nominal, name), dtype=float)
        v[at : at + 9] = (np.diag(a) if a.ndim == 1 else a).ravel()
        v[_N_DIAG + flag] = a.ndim == 1
    v[_N_DRAG : _N_DRAG + 6], v[_N_RCB : _N_RCB + 3] = nominal.drag, nominal.r_cb
    v[_N_LDRAG : _N_LDRAG + 6] = nominal.linear_drag
    packed = nominal.packed()
    for at, src in ((_N_M, P_M), (_N_MINV, P_MINV), (_N_J, P_J), (_N_JINV, P_JINV)):
        v[at : at + 9] = packed[src : src + 9]
    return v


@njit(cache=True, error_model="numpy")
def _perturb(nom, at, diagonal, r, s, out, out_at):
    """out[out_at:+9] = the 3x3 block nom[at:+9] scaled per axis by 1 + r s[k] (a diagonal block) or
    as a whole by 1 + r s[0] (a full one)."""
    for j in range(3):
        for k in range(3):
            f = 1.0 + r * s[j if diagonal else 0]
            out[out_at + 3 * j + k] = nom[at + 3 * j + k] * f if (j == k or not diagonal) else nom[at + 3 * j + k]


@njit(cache=True, error_model="numpy")
def _inverse(A, at, out, out_at):
    """out[out_at:+9] = the inverse of the 3x3 block A[at:+9] (cofactors over the determinant)."""
    m = A[at : at + 9]
    a, b, c, d, e, f, g, h, i = m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]
    c0, c1, c2 = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * c0 + b * c1 + c * c2
    out[out_at : out_at + 9] = np.array([c0, c * h - b * i, b * f - c * e, c1, a * i - c * g, c * d - a * f, c2,
                                         b * g - a * h, a * e - b * d]) / det  # fmt: skip


@njit(cache=True, error_model="numpy")
def _same(x, at, y, y_at, n):
    for k in range(n):
        if x[at + k] != y[y_at + k]:
            return False
    return True


@njit(cache=True, error_model="numpy")
def _draw_episode(u, nom, e, row, rep):
    """One vehicle's episode from its uniforms u (41,) in [0, 1): the perturbed parameters (packed
    into ``row`` when the mismatch is on) and the report ``rep`` (see _R_*), per part in a fixed slot
    of u so that one part's draw does not depend on whether another is on.

    Mismatch, with s = 2u - 1: m' = m (1 + r_m s0) and W' = W (1 + r_m s0) (the weight follows the
    inertial mass), trim = r_t W s16, B' = B + (W' - W) - trim (so W' - B' = W - B + trim); M_A per
    axis by s1..s3, J_A by s4..s6 (the added-mass range), J_b by s7..s9; drag by s10..s15; r_cb
    offset by s17..s19. A matrix the draw leaves unchanged keeps the nominal inverse bit for bit."""
    s = 2.0 * u - 1.0
    rep[:] = 0.0
    if e[_E_MISMATCH] > 0:
        factor = 1.0 + e[_E_MASS] * s[0]
        m, W = nom[0] * factor, nom[1] * factor
        trim = e[_E_TRIM] * nom[1] * s[16]
        rep[0], rep[1], rep[2], rep[3] = m, W, nom[2] + (W - nom[1]) - trim, trim
        _perturb(nom, _N_MA, nom[_N_DIAG] > 0, e[_E_ADDED], s[1:4], rep, _R_MA)
        _perturb(nom, _N_JA, nom[_N_DIAG + 2] > 0, e[_E_ADDED], s[4:7], rep, _R_JA)
        _perturb(nom, _N_JB, nom[_N_DIAG + 1] > 0, e[_E_INERTIA], s[7:10], rep, _R_JB)
        for k in range(6):  # the linear drag of an axis by the quadratic's factor (zero on ODIN: zero)
            rep[_R_DRAG + k] = nom[_N_DRAG + k] * (1.0 + e[_E_DRAG] * s[10 + k])
            row[P_LDRAG + k] = nom[_N_LDRAG + k] * (1.0 + e[_E_DRAG] * s[10 + k])
        for k in range(3):
            rep[_R_RCB + k] = nom[_N_RCB + k] + e[_E_RCB] * s[17 + k]
        for j in range(3):
            for k in range(3):
                row[P_M + 3 * j + k] = (m if j == k else 0.0) + rep[_R_MA + 3 * j + k]
                row[P_J + 3 * j + k] = rep[_R_JB + 3 * j + k] + rep[_R_JA + 3 * j + k]
        for at, inv, nom_at, nom_inv in ((P_M, P_MINV, _N_M, _N_MINV), (P_J, P_JINV, _N_J, _N_JINV)):
            if _same(row, at, nom, nom_at, 9):
                row[inv : inv + 9] = nom[nom_inv : nom_inv + 9]
            else:
                _inverse(row, at, row, inv)
        row[P_DRAG : P_DRAG + 6] = rep[_R_DRAG : _R_DRAG + 6]
        row[P_W], row[P_BUOYANCY] = rep[1], rep[2]
        row[P_RCB : P_RCB + 3] = rep[_R_RCB : _R_RCB + 3]
    if e[_E_CURRENT] > 0:  # the mean: uniform heading, speed uniform in [0, mean_speed]
        heading, speed = 2.0 * math.pi * u[20], e[_E_SPEED] * u[21]
        rep[_R_CURRENT] = speed * math.cos(heading)
        rep[_R_CURRENT + 1] = speed * math.sin(heading)
        rep[_R_CURRENT + 2] = e[_E_VERTICAL] * s[22]
    if e[_E_EXTERNAL] > 0:
        for k in range(6):
            rep[_R_AMP + k] = e[_E_AMPLITUDE] * u[23 + k] * (1.0 if k < 3 else e[_E_RATIO])
            rep[_R_PERIOD + k] = e[_E_PMIN] + (e[_E_PMAX] - e[_E_PMIN]) * u[29 + k]
            rep[_R_PHASE + k] = 2.0 * math.pi * u[35 + k]


@njit(cache=True, error_model="numpy")
def _reset_vehicle(F, C, c, e, nom, world, sensor, words, i, row, rep):
    """Vehicle i's new episode: its world and sensor streams seeded with ``words`` (8 uint64; an
    all-zero state, which xoshiro cannot leave and which has probability 2^-256, is replaced), its
    uniforms drawn from the world stream, its parameters into ``row`` and report into ``rep``
    (:func:`_draw_episode`), its current (in F and in C (N, 3)), sinusoids, filtered noise and
    thruster state set in F."""
    for k in range(4):
        world[k, i], sensor[k, i] = words[k], words[4 + k]
    if world[0, i] == 0 and world[1, i] == 0 and world[2, i] == 0 and world[3, i] == 0:
        world[0, i] = _U1
    if sensor[0, i] == 0 and sensor[1, i] == 0 and sensor[2, i] == 0 and sensor[3, i] == 0:
        sensor[0, i] = _U1
    u = np.empty(_EPISODE_UNIFORMS)
    for k in range(_EPISODE_UNIFORMS):
        u[k] = _next_double(world, i)
    _draw_episode(u, nom, e, row, rep)
    for k in range(3):
        F[_MEAN + k, i] = rep[_R_CURRENT + k]
    norm = math.sqrt(rep[_R_CURRENT] ** 2 + rep[_R_CURRENT + 1] ** 2 + rep[_R_CURRENT + 2] ** 2)
    f = e[_E_BOUND] / norm if norm > e[_E_BOUND] else 1.0
    for k in range(3):
        F[_CUR + k, i] = C[i, k] = rep[_R_CURRENT + k] * f
    for k in range(6):
        step = 2.0 * math.pi / rep[_R_PERIOD + k] * e[_E_DT] if e[_E_EXTERNAL] > 0 else 0.0
        F[_AMP + k, i] = rep[_R_AMP + k]
        F[_SIN + k, i], F[_COS + k, i] = math.sin(rep[_R_PHASE + k]), math.cos(rep[_R_PHASE + k])
        F[_ROT_C + k, i], F[_ROT_S + k, i] = math.cos(step), math.sin(step)
        F[_NOISE + k, i] = 0.0
        F[_APPLIED + k, i] = 0.0
    if e[_E_EXTERNAL] > 0:
        _external_now(F, c, i)


@njit(cache=True, error_model="numpy")
def _reset_vehicles(F, C, c, e, nom, world, sensor, words, index, rows, reports):
    """:func:`_reset_vehicle` for vehicles index[j] in turn, seeded with words[j] (k, 8), their
    parameters into rows[index[j]] and reports into reports[index[j]]."""
    for j in range(index.shape[0]):
        i = index[j]
        _reset_vehicle(F, C, c, e, nom, world, sensor, words[j], i, rows[i], reports[i])


@njit(cache=True, error_model="numpy")
def _load(F, c, force, torque, total_force, total_torque):
    """Before a step: the thrusters' output from the commanded force and torque (N, 3) (first-order
    lag, then saturation; written back into force and torque, the applied control), and the total
    body load, applied plus the external disturbance, into total_force / total_torque (N, 3)."""
    n = F.shape[1]
    actuators, k = c[_C_ACTUATORS] > 0, c[_C_LAG]
    for i in range(n):
        for a in range(6):
            u = force[i, a] if a < 3 else torque[i, a - 3]
            if actuators:
                if k < 1.0:
                    u = F[_APPLIED + a, i] + k * (u - F[_APPLIED + a, i])
                u = min(max(u, -c[_C_LIMITS + a]), c[_C_LIMITS + a])
                F[_APPLIED + a, i] = u
            if a < 3:
                force[i, a] = u
                total_force[i, a] = u + F[_EXT + a, i]
            else:
                torque[i, a - 3] = u
                total_torque[i, a - 3] = u + F[_EXT + a, i]


@njit(cache=True, error_model="numpy")
def _external_now(F, c, i):
    """The external force and torque of vehicle i from its sinusoid and filtered noise, saturated."""
    for a in range(6):
        total = F[_AMP + a, i] * F[_SIN + a, i] + F[_NOISE + a, i]
        F[_EXT + a, i] = min(max(total, -c[_C_EBOUND + a]), c[_C_EBOUND + a])


@njit(cache=True, error_model="numpy")
def _advance(F, C, c, S, Z, raw):
    """After a step: the current's Gauss-Markov deviation and the external disturbance's sinusoid and
    filtered noise advance by one control interval, for every vehicle (normals Z (9, N) from the
    world streams S (4, N)); the current is copied into C (N, 3), as the simulator takes it. The
    sinusoid turns its (sin, cos) pair by the fixed angle omega dt: no sin call per step. Loops run
    over vehicles innermost, on rows of F, so that they vectorise."""
    fill_normals(S, Z, raw)
    n = F.shape[1]
    if c[_C_CURRENT] > 0:
        a, s, bound = c[_C_A], c[_C_S], c[_C_BOUND]
        m0, m1, m2, c0, c1, c2 = F[_MEAN], F[_MEAN + 1], F[_MEAN + 2], F[_CUR], F[_CUR + 1], F[_CUR + 2]
        z0, z1, z2 = Z[0], Z[1], Z[2]
        for i in range(n):
            v0 = m0[i] + (c0[i] - m0[i]) * a + s * z0[i]
            v1 = m1[i] + (c1[i] - m1[i]) * a + s * z1[i]
            v2 = m2[i] + (c2[i] - m2[i]) * a + s * z2[i]
            norm = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            f = bound / norm if norm > bound else 1.0
            c0[i], c1[i], c2[i] = v0 * f, v1 * f, v2 * f
        for i in range(n):
            C[i, 0], C[i, 1], C[i, 2] = c0[i], c1[i], c2[i]
    if c[_C_EXTERNAL] > 0:
        a = c[_C_AE]
        for k in range(6):
            sn, cs, rc, rs = F[_SIN + k], F[_COS + k], F[_ROT_C + k], F[_ROT_S + k]
            noise, amp, ext, z = F[_NOISE + k], F[_AMP + k], F[_EXT + k], Z[3 + k]
            se, bound = c[_C_SE + k], c[_C_EBOUND + k]
            for i in range(n):
                s0, c0 = sn[i], cs[i]
                sn[i] = s0 * rc[i] + c0 * rs[i]
                cs[i] = c0 * rc[i] - s0 * rs[i]
                noise[i] = noise[i] * a + se * z[i]
                ext[i] = min(max(amp[i] * sn[i] + noise[i], -bound), bound)


@njit(cache=True, error_model="numpy")
def _sensor_noise(obs, offsets, sigma, low, high, S, Z, raw, W):
    """In place on the float32 observation rows (k, D): Gaussian noise on the fields at ``offsets``
    (x, Q, v, omega, g; -1: absent) with standard deviations ``sigma`` (5,), normals Z (15, k) from
    the sensor streams S (4, k) (W (3, k): scratch). Q becomes Q exp(hat(n)), g is renormalised; every entry is kept in
    [low, high] (the observation space)."""
    fill_normals(S, Z, raw)
    k = obs.shape[0]
    for f in (0, 2, 3):  # x, v, omega: additive
        at = offsets[f]
        if at < 0:
            continue
        for j in range(3):
            z, sd, lo, hi = Z[3 * f + j], sigma[f], low[at + j], high[at + j]
            for i in range(k):
                obs[i, at + j] = min(max(np.float64(obs[i, at + j]) + sd * z[i], lo), hi)
    # Q exp(hat(w)), w = sd n: the exp's coefficients for every vehicle in a loop that vectorises (the
    # branch-free series; the rare |w| >= 0.05 redone with sin/cos), then the products.
    at, sd = offsets[1], sigma[1]
    z3, z4, z5, wa, wb, wt = Z[3], Z[4], Z[5], W[0], W[1], W[2]
    large = False
    for i in range(k):
        w0, w1, w2 = sd * z3[i], sd * z4[i], sd * z5[i]
        t2 = w0 * w0 + w1 * w1 + w2 * w2
        wa[i], wb[i] = so3.exp_series(t2)
        wt[i] = t2
        large |= t2 >= so3.SERIES_ANGLE2
    if large:
        for i in range(k):
            if wt[i] >= so3.SERIES_ANGLE2:
                wa[i], wb[i] = so3.exp_coefficients(wt[i])
    for i in range(k):
        e = so3.exp_entries_from(sd * z3[i], sd * z4[i], sd * z5[i], wt[i], wa[i], wb[i])
        for r in range(3):
            q = at + 3 * r
            q0, q1, q2 = np.float64(obs[i, q]), np.float64(obs[i, q + 1]), np.float64(obs[i, q + 2])
            obs[i, q] = min(max(q0 * e[0] + q1 * e[3] + q2 * e[6], -1.0), 1.0)
            obs[i, q + 1] = min(max(q0 * e[1] + q1 * e[4] + q2 * e[7], -1.0), 1.0)
            obs[i, q + 2] = min(max(q0 * e[2] + q1 * e[5] + q2 * e[8], -1.0), 1.0)
    at, sd = offsets[4], sigma[4]
    for i in range(k):
        g0 = np.float64(obs[i, at]) + sd * Z[12, i]
        g1 = np.float64(obs[i, at + 1]) + sd * Z[13, i]
        g2 = np.float64(obs[i, at + 2]) + sd * Z[14, i]
        norm = math.sqrt(g0 * g0 + g1 * g1 + g2 * g2)
        obs[i, at] = min(max(g0 / norm, -1.0), 1.0)
        obs[i, at + 1] = min(max(g1 / norm, -1.0), 1.0)
        obs[i, at + 2] = min(max(g2 / norm, -1.0), 1.0)


def episode_constants(config: Disturbances, dt: float) -> np.ndarray:
    """The parts and ranges the episode draw reads (see _E_*), for a world and a control interval dt (s)."""
    e = np.zeros(_E_SIZE)
    m, cur, ext = config.mismatch, config.current, config.external
    if m is not None:
        e[_E_MISMATCH : _E_RCB + 1] = 1.0, m.mass, m.added_mass, m.inertia, m.drag, m.trim, m.r_cb_offset
    if cur is not None:
        e[_E_CURRENT : _E_BOUND + 1] = 1.0, cur.mean_speed, cur.vertical, cur.bound
    if ext is not None:
        e[_E_EXTERNAL : _E_RATIO + 1] = 1.0, ext.amplitude, ext.period_min, ext.period_max, ext.torque_ratio
    e[_E_DT] = dt
    return e


# --------------------------------------------------------------------------- the batched state


class DisturbanceState:
    """Every vehicle's disturbance state, advanced for the whole batch at once.

    Args:
        config: the active :class:`Disturbances`.
        num_envs: N.
        nominal: the mission's vehicle (the mismatch perturbs it).
        action_scale: the env's actuator limits, (6,) forces then torques, or (3,) torques (the
            attitude mission, whose translation is locked).
        control_dt: the control interval (s), over which each step's disturbance is held.
        offsets (np.ndarray): where the observation rows hold x, Q, v, omega, g (-1: absent), (5,) int.
        obs_low (np.ndarray): the observation space's lower bounds (D,).
        obs_high (np.ndarray): its upper bounds (D,).

        thrusters (int | None): the vehicle's number of thrusters (the thruster fault draws one of them).

    Raises ``ValueError`` at construction for a mismatch that could make the buoyancy non-positive or
    |W - B| exceed the force limit (SE(3) missions), or a thruster fault naming a thruster the vehicle
    does not have.
    """

    def __init__(self, config: Disturbances, num_envs: int, nominal: VehicleParams, action_scale: np.ndarray,
                 control_dt: float, offsets, obs_low, obs_high, thrusters: int | None = None):  # fmt: skip
        self.config, self.n, self.nominal, self.dt = config, num_envs, nominal, float(control_dt)
        self._fault_setup(config.thruster_failure, thrusters)
        # Saturation per axis (force then torque); the attitude env's action only has torques, whose
        # limits it gives, while its force limits are unused (translation is locked).
        translation = action_scale.size == 6
        env_limits = action_scale if translation else np.concatenate([np.full(3, np.inf), action_scale])
        act = config.actuators
        self.limits = np.asarray(act.limits, dtype=float) if act is not None and act.limits is not None else env_limits
        if config.mismatch is not None and translation:
            try:
                config.mismatch.check(nominal, float(self.limits[:3].min()))
            except ValueError as exc:
                scale = f" at severity={config.severity:g}" if config.severity != 1.0 else ""
                raise ValueError(f"disturbances {config.name!r}{scale}: {exc}") from None
        self._nom = _nominal_vector(nominal)
        self._e = episode_constants(config, self.dt)
        self._reports = np.zeros((num_envs, _R_SIZE))  # each vehicle's latest draw (see _draw_episode)
        self._drawn = np.zeros(num_envs, dtype=bool)
        self._c = self._constants()
        self._F = np.zeros((_WORLD_ROWS, num_envs))
        self._F[_COS : _COS + 6] = 1.0
        self._current = np.zeros((num_envs, 3))  # the current rows of F, laid out as the simulator takes them
        self._world = np.zeros((4, num_envs), np.uint64)
        self._sensor = np.zeros((4, num_envs), np.uint64)
        self._Z = np.empty((_SENSOR_NORMALS, num_envs))
        self._raw = np.empty((_SENSOR_NORMALS, num_envs), np.uint64)
        self._W = np.empty((3, num_envs))
        self._total_force = np.zeros((num_envs, 3))
        self._total_torque = np.zeros((num_envs, 3))
        self._steps_world = config.current is not None or config.external is not None
        noise = config.sensor_noise
        self._sigma = None if noise is None else np.array([getattr(noise, k) for k in SensorNoise.RANGES])
        self._offsets = np.asarray(offsets, dtype=np.int64)
        self._low, self._high = np.asarray(obs_low, dtype=float), np.asarray(obs_high, dtype=float)
        self.param_rows = np.repeat(nominal.packed()[None], num_envs, axis=0)

    def _constants(self) -> np.ndarray:
        c, dt = np.zeros(_C_SIZE), self.dt
        cur, ext, act = self.config.current, self.config.external, self.config.actuators
        if cur is not None:
            a = math.exp(-dt / cur.tau)
            c[_C_CURRENT], c[_C_A], c[_C_S], c[_C_BOUND] = 1.0, a, cur.sigma * math.sqrt(1 - a * a), cur.bound
        if ext is not None:
            a = math.exp(-dt / ext.tau)
            ratio = np.r_[np.ones(3), np.full(3, ext.torque_ratio)]
            c[_C_EXTERNAL], c[_C_AE] = 1.0, a
            c[_C_SE : _C_SE + 6] = ext.noise * math.sqrt(1 - a * a) * ratio
            c[_C_EBOUND : _C_EBOUND + 6] = ext.force_bound * ratio
        if act is not None:
            c[_C_ACTUATORS] = 1.0
            c[_C_LAG] = 1.0 - math.exp(-dt / act.tau) if act.tau > 0 else 1.0
            c[_C_LIMITS : _C_LIMITS + 6] = self.limits
        return c

    # ------------------------------------------------------------------ views

    @property
    def current(self) -> np.ndarray:
        """Each vehicle's water velocity now (N, 3), m/s (the state itself: read, don't write)."""
        return self._current

    @property
    def force(self) -> np.ndarray:
        """Each vehicle's external body force now (N, 3), N (a view)."""
        return self._F[_EXT : _EXT + 3].T

    @property
    def torque(self) -> np.ndarray:
        """Each vehicle's external body torque now (N, 3), Nm (a view)."""
        return self._F[_EXT + 3 : _EXT + 6].T

    # ------------------------------------------------------------------ reset

    def reset(self, index: int, rng: np.random.Generator) -> dict:
        """Start vehicle ``index``'s episode: both its streams seeded afresh with 512 bits of ``rng``
        (the env's np_random: eight raw 64-bit outputs of its bit generator), then its draws from the
        world stream in a fixed order (parameters into :attr:`param_rows`, current mean, sinusoids).
        Returns its :meth:`report`."""
        self.reset_vehicles(np.array([index]), rng.bit_generator.random_raw(8)[None])
        return self.report(index)

    def reset_vehicles(self, index, words) -> None:
        """Start the episodes of the vehicles ``index`` (k,) at once, vehicle index[j]'s streams seeded
        with ``words[j]`` (k, 8) uint64, the eight raw outputs :meth:`reset` draws from its env's
        generator: each vehicle's draw is :meth:`reset`'s, bit for bit."""
        index = np.asarray(index, dtype=np.int64)
        words = np.ascontiguousarray(words, dtype=np.uint64)
        if words.shape != (index.shape[0], 8):
            raise ValueError(f"words must have shape ({index.shape[0]}, 8), got {words.shape}")
        _reset_vehicles(self._F, self._current, self._c, self._e, self._nom, self._world, self._sensor, words,
                        index, self.param_rows, self._reports)  # fmt: skip
        self._drawn[index] = True
        if self.config.thruster_failure is not None:
            self._draw_faults(index, words)

    # ------------------------------------------------------------------ the thruster fault

    FAULT_STREAM_TAG = 0x7468727573746572  # "thruster": keeps the fault's stream apart from the others
    """Appended to a vehicle's eight seed words to seed its fault stream (numpy's SeedSequence)."""

    def _fault_setup(self, fault, thrusters) -> None:
        """The fault's per-vehicle tables: onset (N, n) (inf: never) and factor (N, n) (1: healthy)."""
        n = 0 if thrusters is None else int(thrusters)
        if fault is not None:
            if n == 0:
                raise ValueError("disturbances: the thruster_failure part needs a vehicle with thrusters "
                                 "(action_mode='thrusters')")  # fmt: skip
            if fault.thruster is not None and fault.thruster >= n:
                raise ValueError(f"ThrusterFault.thruster must be < {n} (the vehicle's thrusters), "
                                 f"got {fault.thruster}")  # fmt: skip
        self.failure_onset = np.full((self.n, n), np.inf)
        """Each vehicle's thruster failure onsets (N, n), s (inf: never); set at reset."""
        self.failure_factor = np.ones((self.n, n))
        """Each vehicle's thrust factors from the onset on (N, n) (1: healthy)."""
        self._fault = np.zeros((self.n, 3))  # thruster, factor, onset of each vehicle's latest draw

    def _draw_faults(self, index, words) -> None:
        """Each vehicle's fault for its new episode, from its own stream (see :class:`ThrusterFault`)."""
        fault, n = self.config.thruster_failure, self.failure_onset.shape[1]
        for i, w in zip(index.tolist(), words.tolist(), strict=True):
            rng = np.random.default_rng([*w, self.FAULT_STREAM_TAG])
            u = rng.random(2)
            j = fault.thruster if fault.thruster is not None else min(int(u[0] * n), n - 1)
            onset = fault.onset_min + (fault.onset_max - fault.onset_min) * u[1]
            self.failure_onset[i], self.failure_factor[i] = np.inf, 1.0
            self.failure_onset[i, j], self.failure_factor[i, j] = onset, 1.0 - fault.loss
            self._fault[i] = j, 1.0 - fault.loss, onset

    def report(self, index: int) -> dict:
        """What vehicle ``index``'s latest reset drew ({} before its first): ``info["disturbance"]``, with
        the world's ``name`` and ``severity``, then parameters with the trim in N, current mean in m/s,
        the sinusoids' amplitudes in N / Nm and periods in s, for the parts that are on."""
        if not self._drawn[index]:
            return {}
        c, rep = self.config, self._reports[index]
        report = {"world": c.name, "severity": float(c.severity)}  # a logged draw names its world
        if c.mismatch is not None:
            report["params"] = {
                "mass": float(rep[0]), "weight": float(rep[1]), "buoyancy": float(rep[2]), "trim": float(rep[3]),
                "r_cb": rep[_R_RCB : _R_RCB + 3].tolist(), "added_mass": rep[_R_MA : _R_MA + 9 : 4].tolist(),
                "inertia": (rep[_R_JB : _R_JB + 9 : 4] + rep[_R_JA : _R_JA + 9 : 4]).tolist(),  # diag(J_b + J_A)
                "drag": rep[_R_DRAG : _R_DRAG + 6].tolist(),
            }  # fmt: skip
        if c.current is not None:
            report["current_mean"] = rep[_R_CURRENT : _R_CURRENT + 3].tolist()
        if c.external is not None:
            report["external_amplitude"] = rep[_R_AMP : _R_AMP + 6].tolist()
            report["external_period"] = rep[_R_PERIOD : _R_PERIOD + 6].tolist()
        if c.thruster_failure is not None:
            j, factor, onset = self._fault[index]
            report["thruster_failure"] = {"thruster": int(j), "factor": float(factor), "onset": float(onset)}
        return report

    @property
    def reports(self) -> Sequence:
        """Every vehicle's :meth:`report`, as a read-only sequence (each built when read: a batched
        reset of many vehicles does not build dicts nobody reads)."""
        return _Reports(self)

    # ------------------------------------------------------------------ step

    def load(self, force: np.ndarray, torque: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The thrusters act on the commanded ``force`` and ``torque`` (N, 3) (changed in place into the
        applied control); returns the total body load (applied + external), two (N, 3) arrays."""
        _load(self._F, self._c, force, torque, self._total_force, self._total_torque)
        return self._total_force, self._total_torque

    def advance(self) -> None:
        """Advance the current and the external disturbance by one control interval (all vehicles)."""
        if self._steps_world:
            _advance(self._F, self._current, self._c, self._world, self._Z[:_STEP_NORMALS], self._raw[:_STEP_NORMALS])

    def add_sensor_noise(self, obs: np.ndarray, index=None) -> None:
        """Sensor noise, in place, on the float32 observation rows ``obs`` of every vehicle (index None)
        or of the vehicles in ``index`` (one row each, in that order). No-op without sensor noise."""
        if self._sigma is None:
            return
        args = (self._offsets, self._sigma, self._low, self._high)
        if index is None:
            _sensor_noise(obs, *args, self._sensor, self._Z, self._raw, self._W)
            return
        S = self._sensor[:, index]
        k = S.shape[1]
        _sensor_noise(obs, *args, S, np.empty((_SENSOR_NORMALS, k)), np.empty((_SENSOR_NORMALS, k), np.uint64),
                      np.empty((3, k)))  # fmt: skip
        self._sensor[:, index] = S


class _Reports(Sequence):
    """:attr:`DisturbanceState.reports`: vehicle i's report, built when read."""

    def __init__(self, state: DisturbanceState):
        self._state = state

    def __len__(self) -> int:
        return self._state.n

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self[i] for i in range(len(self))[index]]
        return self._state.report(range(len(self))[index])  # an IndexError out of range, like a list


# --------------------------------------------------------------------------- the presets with sensors

from .sensors import Sensors  # noqa: E402  (here: auv_gym.sensors imports this module's streams above)

PRESETS["sensors"] = Disturbances(sensors=Sensors(), name="sensors")
PRESETS["ocean-sensors"] = replace(PRESETS["ocean"], sensors=Sensors(), name="ocean-sensors")
