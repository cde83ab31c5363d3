"""Disturbances, model mismatch, sensor noise and actuator dynamics: the world beyond the thesis.

The thesis assumes a perfectly known vehicle in still water and leaves bounded, time-varying
disturbances to future work (Chapter 11). Each part here is optional, seeded through the env's
``np_random`` (one generator per vehicle) and composable; all are off by default. Baseline
controllers keep the *nominal* model: only the simulated vehicle changes.

Parts (see each dataclass): :class:`Current`, :class:`ExternalDisturbance`, :class:`ModelMismatch`,
:class:`SensorNoise`, :class:`Actuators`, bundled by :class:`Disturbances`. Presets (:data:`PRESETS`):

- ``"nominal"``: the thesis' world; identical, to the last bit, to passing no disturbances.
- ``"ocean"``: a realistic mix of everything (the *evaluation* distribution).
- ``"ocean-train"``: the same parts, milder (the *training* distribution), so agents can be trained
  on one distribution and evaluated on a harder, partly unseen one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace

import numpy as np

from .params import VehicleParams
from .validation import nonnegative_number


def _check_nonneg(obj, *names):
    for name in names:
        nonnegative_number(getattr(obj, name), f"{type(obj).__name__}.{name}")


@dataclass(frozen=True)
class Current:
    """Inertial water velocity: a mean drawn per episode plus first-order Gauss-Markov variation.

    The mean's horizontal direction is uniform, its speed uniform in [0, mean_speed] (m/s), its
    vertical component uniform in [-vertical, vertical]. Each control step the deviation d follows
    d <- d exp(-dt / tau) + sigma sqrt(1 - exp(-2 dt / tau)) xi (xi standard normal per axis), and the
    total current is scaled back onto the ball |c| <= bound whenever it leaves it.
    """

    mean_speed: float = 0.2
    vertical: float = 0.02
    sigma: float = 0.03
    tau: float = 20.0
    bound: float = 0.35

    def __post_init__(self):
        _check_nonneg(self, "mean_speed", "vertical", "sigma", "bound")
        if not (np.isfinite(self.tau) and self.tau > 0):
            raise ValueError(f"Current.tau must be a finite number > 0 (s), got {self.tau!r}")


@dataclass(frozen=True)
class ExternalDisturbance:
    """Bounded, time-varying body force and torque (phi_d, tau_d of docs/model.md).

    Per axis: a slow sinusoid (amplitude uniform in [0, amplitude], period uniform in
    [period_min, period_max] s, random phase) plus first-order filtered white noise (std
    ``noise``, time constant ``tau``), the sum saturated at ``force_bound`` / ``torque_bound``.
    Force quantities in N, torque quantities are ``torque_ratio`` times them in Nm.
    """

    amplitude: float = 8.0
    noise: float = 3.0
    tau: float = 2.0
    period_min: float = 5.0
    period_max: float = 20.0
    force_bound: float = 15.0
    torque_ratio: float = 0.25

    @property
    def torque_bound(self) -> float:
        return self.force_bound * self.torque_ratio

    def __post_init__(self):
        _check_nonneg(self, "amplitude", "noise", "force_bound", "torque_ratio")
        if not (self.tau > 0 and 0 < self.period_min <= self.period_max):
            raise ValueError("ExternalDisturbance needs tau > 0 and 0 < period_min <= period_max")


@dataclass(frozen=True)
class ModelMismatch:
    """Per-episode relative perturbation of the simulated vehicle (uniform in [-r, r] per quantity).

    mass (weight follows, W = m g), added mass and inertia (per axis), drag (per coefficient),
    buoyancy (relative to the nominal B) and the centre of buoyancy (``r_cb_offset``, metres per axis).
    """

    mass: float = 0.05
    added_mass: float = 0.2
    inertia: float = 0.1
    drag: float = 0.3
    buoyancy: float = 0.002
    r_cb_offset: float = 0.003

    def __post_init__(self):
        _check_nonneg(self, *(f.name for f in fields(self)))
        for name in ("mass", "added_mass", "inertia", "drag"):
            if getattr(self, name) >= 1:
                raise ValueError(f"ModelMismatch.{name} must be < 1 (a relative range), got {getattr(self, name)}")

    def sample(self, nominal: VehicleParams, rng: np.random.Generator) -> VehicleParams:
        """A perturbed copy of ``nominal`` (diagonal matrices per axis, full ones by one factor)."""

        def scaled(value, r):
            a = np.asarray(value, dtype=float)
            return a * (1.0 + rng.uniform(-r, r, size=3)) if a.ndim == 1 else a * (1.0 + rng.uniform(-r, r))

        g = nominal.weight / nominal.mass
        mass = nominal.mass * (1.0 + rng.uniform(-self.mass, self.mass))
        return nominal.replace(
            mass=mass,
            weight=mass * g,
            added_mass=scaled(nominal.added_mass, self.added_mass),
            inertia=scaled(nominal.inertia, self.inertia),
            drag=np.asarray(nominal.drag) * (1.0 + rng.uniform(-self.drag, self.drag, size=6)),
            buoyancy=nominal.buoyancy * (1.0 + rng.uniform(-self.buoyancy, self.buoyancy)),
            r_cb=np.asarray(nominal.r_cb) + rng.uniform(-self.r_cb_offset, self.r_cb_offset, size=3),
        )


@dataclass(frozen=True)
class SensorNoise:
    """Gaussian noise on the observation (the info's errors stay true). Standard deviations:
    position error ``position`` (m), attitude error ``attitude`` (rad, applied as Q exp(hat(n)), so Q
    stays a rotation), ``velocity`` (m/s), ``angular_velocity`` (rad/s), gravity direction ``gravity``
    (renormalised). Reference terms and the phase are exact (the reference is known)."""

    position: float = 0.02
    attitude: float = 0.01
    velocity: float = 0.01
    angular_velocity: float = 0.005
    gravity: float = 0.005

    def __post_init__(self):
        _check_nonneg(self, *(f.name for f in fields(self)))


@dataclass(frozen=True)
class Actuators:
    """Thrusters: first-order lag (time constant ``tau`` s; 0 = instantaneous) and per-axis
    saturation ``limits`` (3 force limits in N then 3 torque limits in Nm; None = the env's limits)."""

    tau: float = 0.15
    limits: tuple | None = None

    def __post_init__(self):
        _check_nonneg(self, "tau")
        if self.limits is not None:
            lim = np.asarray(self.limits, dtype=float)
            if lim.shape != (6,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0):
                raise ValueError(
                    f"Actuators.limits must be 6 finite numbers > 0 (N, N, N, Nm, Nm, Nm), got {self.limits!r}"
                )


@dataclass(frozen=True)
class Disturbances:
    """The composable bundle; each part None (off) or its dataclass."""

    current: Current | None = None
    external: ExternalDisturbance | None = None
    mismatch: ModelMismatch | None = None
    sensor_noise: SensorNoise | None = None
    actuators: Actuators | None = None
    name: str = field(default="custom", compare=False)

    @property
    def active(self) -> bool:
        return any(getattr(self, f.name) is not None for f in fields(self) if f.name != "name")


PRESETS = {
    "nominal": Disturbances(name="nominal"),
    "ocean": Disturbances(Current(), ExternalDisturbance(), ModelMismatch(), SensorNoise(), Actuators(), "ocean"),
    "ocean-train": Disturbances(
        Current(mean_speed=0.12, sigma=0.02, bound=0.25),
        ExternalDisturbance(amplitude=5.0, noise=2.0, force_bound=10.0),
        ModelMismatch(mass=0.03, added_mass=0.1, inertia=0.05, drag=0.15, buoyancy=0.001, r_cb_offset=0.002),
        SensorNoise(position=0.01, attitude=0.005, velocity=0.005, angular_velocity=0.003, gravity=0.003),
        Actuators(tau=0.1),
        "ocean-train",
    ),
}


def resolve(disturbances) -> Disturbances | None:
    """A :class:`Disturbances` (or None when nothing is active) from a preset name, a
    ``Disturbances``, a dict of part overrides on top of ``"ocean"`` (``{"current": None}`` turns a
    part off), or None."""
    if disturbances is None:
        return None
    if isinstance(disturbances, str):
        if disturbances not in PRESETS:
            raise ValueError(f"unknown disturbances preset {disturbances!r}; choose one of {sorted(PRESETS)}")
        d = PRESETS[disturbances]
    elif isinstance(disturbances, Disturbances):
        d = disturbances
    elif isinstance(disturbances, dict):
        allowed = {f.name for f in fields(Disturbances)} - {"name"}
        unknown = set(disturbances) - allowed
        if unknown:
            raise ValueError(f"disturbances: unknown parts {sorted(unknown)}; allowed {sorted(allowed)}")
        d = replace(PRESETS["ocean"], name="custom", **disturbances)
    else:
        raise ValueError(f"disturbances must be None, a preset name, a dict or a Disturbances, got {disturbances!r}")
    return d if d.active else None


class DisturbanceState:
    """Per-vehicle disturbance state for a batch (updated once per control step)."""

    def __init__(self, config: Disturbances, num_envs: int, nominal: VehicleParams, action_scale: np.ndarray):
        self.config, self.n, self.nominal = config, num_envs, nominal
        self.current = np.zeros((num_envs, 3))
        self.current_mean = np.zeros((num_envs, 3))
        self.force = np.zeros((num_envs, 3))
        self.torque = np.zeros((num_envs, 3))
        self._noise = np.zeros((num_envs, 6))  # filtered-noise part of the external disturbance
        self._sin = np.zeros((num_envs, 3, 6))  # amplitude, angular frequency, phase per axis
        self.applied = np.zeros((num_envs, 6))  # thruster output (lag state)
        # Saturation per axis (force then torque); the attitude env's action only has torques, whose
        # limits it gives, while its force limits are unused (translation is locked).
        env_limits = action_scale if action_scale.size == 6 else np.concatenate([np.full(3, np.inf), action_scale])
        lim = config.actuators.limits if config.actuators is not None else None
        self.limits = np.asarray(lim, dtype=float) if lim is not None else env_limits
        self.params: list[VehicleParams] = [nominal] * num_envs

    def reset(self, i: int, rng: np.random.Generator) -> dict:
        """Draw vehicle i's episode: parameters, current mean, disturbance sinusoids. Returns a report."""
        c = self.config
        report = {}
        if c.mismatch is not None:
            self.params[i] = c.mismatch.sample(self.nominal, rng)
            p = self.params[i]
            report["params"] = {"mass": p.mass, "weight": p.weight, "buoyancy": p.buoyancy, "r_cb": list(p.r_cb),
                                "added_mass": list(np.diag(p.M) - p.mass), "inertia": list(np.diag(p.J)),
                                "drag": list(p.drag)}  # fmt: skip
        if c.current is not None:
            heading = rng.uniform(0, 2 * np.pi)
            speed = rng.uniform(0, c.current.mean_speed)
            self.current_mean[i] = [speed * math.cos(heading), speed * math.sin(heading),
                                    rng.uniform(-c.current.vertical, c.current.vertical)]  # fmt: skip
            self.current[i] = self._bounded(self.current_mean[i], c.current.bound)
            report["current_mean"] = self.current_mean[i].tolist()
        if c.external is not None:
            e = c.external
            amp = rng.uniform(0, e.amplitude, size=6) * np.r_[np.ones(3), np.full(3, e.torque_ratio)]
            period = rng.uniform(e.period_min, e.period_max, size=6)
            self._sin[i] = [amp, 2 * np.pi / period, rng.uniform(0, 2 * np.pi, size=6)]
            self._noise[i] = 0.0
            self._set_external(i, 0.0)
            report["external_amplitude"] = amp.tolist()
        self.applied[i] = 0.0
        return report

    @staticmethod
    def _bounded(v, bound):
        norm = np.linalg.norm(v)
        return v * (bound / norm) if norm > bound else v

    def _set_external(self, i, t):
        e = self.config.external
        amp, omega, phase = self._sin[i]
        total = amp * np.sin(omega * t + phase) + self._noise[i]
        bound = np.r_[np.full(3, e.force_bound), np.full(3, e.torque_bound)]
        total = np.clip(total, -bound, bound)
        self.force[i], self.torque[i] = total[:3], total[3:]

    def advance(self, rngs, t: np.ndarray, dt: float) -> None:
        """Update currents and external disturbances to time t (+ dt), one draw per vehicle."""
        c = self.config
        if c.current is not None:
            a = math.exp(-dt / c.current.tau)
            s = c.current.sigma * math.sqrt(1 - a * a)
            for i in range(self.n):
                d = (self.current[i] - self.current_mean[i]) * a + s * rngs[i].normal(size=3)
                self.current[i] = self._bounded(self.current_mean[i] + d, c.current.bound)
        if c.external is not None:
            e = c.external
            a = math.exp(-dt / e.tau)
            s = math.sqrt(1 - a * a)
            scale = e.noise * np.r_[np.ones(3), np.full(3, e.torque_ratio)]
            for i in range(self.n):
                self._noise[i] = self._noise[i] * a + s * scale * rngs[i].normal(size=6)
                self._set_external(i, t[i])

    def actuate(self, command: np.ndarray, dt: float) -> np.ndarray:
        """Thruster output (N, 6) for a commanded force/torque: first-order lag, then saturation."""
        act = self.config.actuators
        if act is None:
            return command
        if act.tau > 0:
            self.applied += (1 - math.exp(-dt / act.tau)) * (command - self.applied)
        else:
            self.applied[:] = command
        self.applied = np.clip(self.applied, -self.limits, self.limits)
        return self.applied

    def noisy_observation(self, obs: np.ndarray, slices: dict, rngs) -> np.ndarray:
        """Observation with sensor noise (per vehicle, own generator); the input is not modified."""
        from . import so3

        noise = self.config.sensor_noise
        out = obs.astype(np.float64)
        for i in range(out.shape[0]):
            rng = rngs[i]
            if "x" in slices:
                out[i, slices["x"]] += noise.position * rng.normal(size=3)
                out[i, slices["v"]] += noise.velocity * rng.normal(size=3)
            Q = out[i, slices["Q"]].reshape(3, 3) @ so3.exp(noise.attitude * rng.normal(size=3))
            out[i, slices["Q"]] = Q.ravel()
            out[i, slices["omega"]] += noise.angular_velocity * rng.normal(size=3)
            g = out[i, slices["g"]] + noise.gravity * rng.normal(size=3)
            out[i, slices["g"]] = g / np.linalg.norm(g)
        return out.astype(np.float32)
