"""Functional environments in the gymnax style: the thesis missions as pure JAX functions.

``env, params = auv_gym.jax.make("AUVHeave-v0")`` gives an env with gymnax's API::

    obs, state = env.reset(key, params)
    obs, state, reward, done, info = env.step(key, state, action, params)   # resets itself when done

Observation, reward, termination and truncation are those of the Gymnasium env of the same id in
the nominal world (``disturbances=None``), read from the same tables (the observation fields of
:data:`auv_gym.envs.core.SE3_FIELDS`, the reward weights of :mod:`auv_gym.envs.reward`, the mission's
reference and vehicle, the thruster tables). ``tests/test_jax_envs.py`` steps both from the same
initial state with the same actions and compares them step by step. The random initial errors are
drawn from the same distribution as the Gymnasium envs' but with JAX's generator (so not the same
draws): to reproduce a Gymnasium episode, start from its initial errors with
:meth:`TrackingEnv.reset_to_errors` or from its state with :meth:`TrackingEnv.reset_to_state`.

Two options of the Gymnasium envs carry over: ``vehicle`` (``"odin"``, ``"bluerov2-heavy"``) and
``action_mode`` (``"direct"``: a normalised wrench; ``"thrusters"``: one command per thruster, through
the thruster model of :mod:`auv_gym.jax.thrusters`, whose lag state rides in :class:`EnvState`). The
BlueROV2 ids (``BlueROV2Heave-v0`` ...) default to their registered ones. ``AUVTrack-v0`` is
:class:`TrackEnv`: its references are drawn per episode, from a bank of references drawn by
:mod:`auv_gym.trajectories` (see there).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..envs import reward as reward_module
from ..envs.core import (
    MAX_ANGULAR_VELOCITY_ERROR,
    MAX_POSITION_ERROR,
    PREVIEW_POSITION_BOUND,
    SE3_FIELDS,
    SO3_FIELDS,
    observation_bounds,
    preview_fields,
)
from ..envs.initial_errors import InitialErrorSampler
from ..envs.registry import DEFAULT_CONTROL_DT, env_entry
from ..integrators import get_integrator
from ..missions import get_mission, parse_initial_errors
from ..references import EulerLinearAttitude, SegmentPath
from ..validation import choice, positive_number
from ..vehicles import fly, get_vehicle
from .physics import Vehicle, cross, rotation, rotation_angle, so3_exp, step
from .thrusters import Thrusters, thruster_wrench

ACTION_MODES = ("direct", "thrusters")
"""The ``action_mode`` values the functional envs implement (the Gymnasium envs' residual modes are not here)."""

REASONS = ("", "non-finite state", "position error", "angular velocity error")
"""Termination codes of ``info["reason"]`` (as :data:`auv_gym.envs.core.REASONS`)."""


class EnvParams(NamedTuple):
    """The env's numeric parameters (a pytree: may be traced, batched or differentiated).

    Fields: ``vehicle`` (:class:`~auv_gym.jax.Vehicle`, the simulated vehicle), ``reward_weights`` and
    ``reward_scales`` (4,) (position, attitude, velocity, angular velocity), ``effort_weight``,
    ``max_steps_in_episode`` (the Gymnasium TimeLimit's ``max_episode_steps``); ``thrusters`` (a
    :class:`~auv_gym.jax.thrusters.Thrusters`, thruster mode; else None: a failure is
    ``params._replace(thrusters=params.thrusters.failed(i))``); ``references`` (a
    :class:`DrawnReference` with a leading axis, the bank :class:`TrackEnv` resets draw from; else None).
    """

    vehicle: Vehicle
    reward_weights: jax.Array
    reward_scales: jax.Array
    effort_weight: jax.Array
    max_steps_in_episode: jax.Array
    thrusters: Thrusters | None = None
    references: DrawnReference | None = None


class DrawnReference(NamedTuple):
    """One drawn reference of :mod:`auv_gym.trajectories` as arrays (its
    :class:`~auv_gym.trajectories.DrawnReference` tables): ``kind`` (0 segments, 1 smooth), ``duration``
    (s), ``n_segments``, ``segments`` (MAX_SEGMENTS, 18, zero-padded), ``coefficients`` (24,)."""

    kind: jax.Array
    duration: jax.Array
    n_segments: jax.Array
    segments: jax.Array
    coefficients: jax.Array

    @classmethod
    def from_drawn(cls, reference) -> DrawnReference:
        """The arrays of an :class:`auv_gym.trajectories.DrawnReference` (float64 numpy arrays)."""
        h = reference.header[0]
        return cls(np.int32(h[0]), np.float64(h[1]), np.int32(h[2]), np.array(reference.segment_table[0]),
                   np.array(reference.coefficient_table[0]))  # fmt: skip


class EnvState(NamedTuple):
    """One vehicle's episode: the packed physics state ``x`` (18,), the control steps taken, the
    applied control (6,) of the last step (N, Nm); ``thrust`` (n,), the thrusters' lag state (N;
    thruster mode, else None); ``reference``, the episode's :class:`DrawnReference` (:class:`TrackEnv`,
    else None)."""

    x: jax.Array
    steps: jax.Array
    control: jax.Array
    thrust: jax.Array | None = None
    reference: DrawnReference | None = None


def safe_norm(v):
    """|v| over the last axis, with a finite (zero) gradient at v = 0."""
    s2 = jnp.sum(v * v, axis=-1)
    positive = s2 > 0.0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, s2, 1.0)), 0.0)


# --------------------------------------------------------------------------- references


def _quintic(tau):
    tau = jnp.clip(tau, 0.0, 1.0)
    t2 = tau * tau
    return (t2 * tau * (10.0 - 15.0 * tau + 6.0 * t2), 30.0 * t2 * (1.0 - 2.0 * tau + t2),
            60.0 * tau * (1.0 - 3.0 * tau + 2.0 * t2))  # fmt: skip


def segment_reference(t, table, n_segments=None):
    """The packed reference row (24,) at time ``t`` of a segment table (:attr:`auv_gym.references.SegmentPath.table`):
    :func:`auv_gym.references.segment_row` in JAX. ``n_segments``: the table's rows in use (a padded
    table, as the drawn references'; default all)."""
    table = jnp.asarray(table)
    rows = np.arange(1, table.shape[0])
    started = t >= table[1:, 0]
    if n_segments is not None:
        started = started & (rows < n_segments)
    k = jnp.sum(started) if table.shape[0] > 1 else 0
    seg = table[k]
    T = seg[1]
    s, ds, dds = _quintic((t - seg[0]) / T)
    rate, accel = ds / T, dds / (T * T)
    b0, R0, d = seg[3:6], seg[6:15].reshape(3, 3), seg[15:18]
    translation = seg[2] == 0.0
    col = R0.T @ d  # nu = R0^T b', nu' = R0^T b'' (constant attitude)
    zero = jnp.zeros(3, table.dtype)
    b = jnp.where(translation, b0 + s * d, b0)
    R = jnp.where(translation, R0, R0 @ so3_exp(s * d))
    nu, dnu = jnp.where(translation, rate * col, zero), jnp.where(translation, accel * col, zero)
    Om, dOm = jnp.where(translation, zero, rate * d), jnp.where(translation, zero, accel * d)
    return jnp.concatenate([b, R.reshape(9), nu, Om, dnu, dOm])


def euler_linear_reference(t, c):
    """The packed reference row (24,) of :class:`auv_gym.references.EulerLinearAttitude` with coefficients
    ``c`` (rates (3), offsets (3), duration): its compiled evaluation in JAX."""
    c = jnp.asarray(c)
    moving = t <= c[6]
    tn = jnp.where(moving, t, c[6])
    dphi, dth, dpsi = (jnp.where(moving, c[i], 0.0) for i in range(3))
    phi, th, psi = c[3] + c[0] * tn, c[4] + c[1] * tn, c[5] + c[2] * tn
    cf, sf, ct, st, cp, sp = jnp.cos(phi), jnp.sin(phi), jnp.cos(th), jnp.sin(th), jnp.cos(psi), jnp.sin(psi)
    R = jnp.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf, sp * ct, sp * st * sf + cp * cf,
                   sp * st * cf - cp * sf, -st, ct * sf, ct * cf])  # fmt: skip
    Om = jnp.stack([dphi - dpsi * st, dth * cf + dpsi * ct * sf, -dth * sf + dpsi * ct * cf])
    dOm = jnp.stack([-ct * dpsi * dth, -sf * dth * dphi - st * sf * dpsi * dth + ct * cf * dpsi * dphi,
                     -cf * dth * dphi - st * cf * dpsi * dth - ct * sf * dpsi * dphi])  # fmt: skip
    zero = jnp.zeros(3, c.dtype)
    return jnp.concatenate([zero, R, zero, Om, zero, dOm])


def smooth_reference(t, duration, c):
    """The packed reference row (24,) at time ``t`` of a smooth curve of ``duration`` with coefficients
    ``c`` (24,): :func:`auv_gym.trajectories._smooth_row` in JAX (term by term)."""
    c = jnp.asarray(c)
    s, ds, dds = _quintic(t / duration)
    sd, sdd = ds / duration, dds / (duration * duration)
    wk = np.pi * np.arange(1, 4)
    a = c[6:].reshape(6, 3)
    sn, cs = jnp.sin(wk * s), jnp.cos(wk * s)
    f = c[:6] * s + jnp.sum(a * sn, axis=1)
    f1 = c[:6] + jnp.sum(a * wk * cs, axis=1)
    f2 = -jnp.sum(a * wk * wk * sn, axis=1)
    q, dq, ddq = f, f1 * sd, f2 * sd * sd + f1 * sdd
    phi, th, psi = q[3], q[4], q[5]
    dphi, dth, dpsi = dq[3], dq[4], dq[5]
    ddphi, ddth, ddpsi = ddq[3], ddq[4], ddq[5]
    cf, sf, ct, st, cp, sp = jnp.cos(phi), jnp.sin(phi), jnp.cos(th), jnp.sin(th), jnp.cos(psi), jnp.sin(psi)
    R = jnp.stack([cp * ct, cp * st * sf - sp * cf, cp * st * cf + sp * sf, sp * ct, sp * st * sf + cp * cf,
                   sp * st * cf - cp * sf, -st, ct * sf, ct * cf]).reshape(3, 3)  # fmt: skip
    Om = jnp.stack([dphi - dpsi * st, dth * cf + dpsi * ct * sf, -dth * sf + dpsi * ct * cf])
    dOm = jnp.stack([ddphi - ddpsi * st - dpsi * dth * ct,
                     ddth * cf - dth * dphi * sf + ddpsi * ct * sf - dpsi * dth * st * sf + dpsi * dphi * ct * cf,
                     -ddth * sf - dth * dphi * cf + ddpsi * ct * cf - dpsi * dth * st * cf
                     - dpsi * dphi * ct * sf])  # fmt: skip
    nu = R.T @ dq[0:3]
    dnu = R.T @ ddq[0:3] - cross(Om, nu)
    return jnp.concatenate([q[0:3], R.reshape(9), nu, Om, dnu, dOm])


def drawn_reference(t, ref: DrawnReference):
    """The packed reference row (24,) at time ``t`` of a :class:`DrawnReference` (either family; both are
    evaluated and one selected, so that it vmaps over a batch of mixed kinds)."""
    seg = segment_reference(t, ref.segments, ref.n_segments)
    smooth = smooth_reference(t, ref.duration, ref.coefficients)
    return jnp.where(ref.kind == 0, seg, smooth)


def reference_function(reference):
    """``ref(t) -> (24,)`` for a mission's reference (a SegmentPath or an EulerLinearAttitude)."""
    if isinstance(reference, SegmentPath):
        table = reference.table
        return lambda t: segment_reference(t, table)
    if isinstance(reference, EulerLinearAttitude):
        coeffs = np.array(reference._coeffs)
        return lambda t: euler_linear_reference(t, coeffs)
    raise ValueError(f"auv_gym.jax has no twin of the reference {type(reference).__name__}; "
                     "use a SegmentPath or an EulerLinearAttitude")  # fmt: skip


# --------------------------------------------------------------------------- errors, observation


def tracking_errors(x, ref, attitude_only=False):
    """Tracking errors (docs/model.md, Section 4) of packed state x (18,) about packed reference row
    ``ref`` (24,): dict of x (position error), Q, v, omega, nu_t, g = R^T e3."""
    R, Rr = rotation(x), ref[3:12].reshape(3, 3)
    Q = Rr.T @ R
    e = jnp.zeros(3, x.dtype) if attitude_only else Rr.T @ (x[0:3] - ref[0:3])
    nu_t = ref[12:15] + cross(ref[15:18], e)
    return {"x": e, "Q": Q, "v": x[12:15] - Q.T @ nu_t, "omega": x[15:18] - Q.T @ ref[15:18], "nu_t": nu_t,
            "g": x[9:12]}  # fmt: skip


def error_norms(err):
    """(|x|, |log Q|, |v|, |omega|): the reward's and the termination's error norms."""
    return jnp.stack([safe_norm(err["x"]), rotation_angle(err["Q"]), safe_norm(err["v"]), safe_norm(err["omega"])])


def observation(err, ref, phase, fields, extra=None):
    """The observation vector (float32) laid out by ``fields`` (:data:`auv_gym.envs.core.SE3_FIELDS`
    or ``SO3_FIELDS``, or the track env's), Q and g clipped to [-1, 1] as the numba kernel does;
    ``extra``: the values of further fields by name (the preview's)."""
    values = {"x": err["x"], "Q": jnp.clip(err["Q"].reshape(9), -1.0, 1.0), "v": err["v"], "omega": err["omega"],
              "g": jnp.clip(err["g"], -1.0, 1.0), "nu_r": ref[12:15], "Omega_r": ref[15:18], "dnu_r": ref[18:21],
              "dOmega_r": ref[21:24], "phase": jnp.reshape(phase, (1,)), **(extra or {})}  # fmt: skip
    return jnp.concatenate([values[name] for name, *_ in fields]).astype(jnp.float32)


def reward(norms, action, params: EnvParams):
    """r = 1 - sum_k w_k tanh(e_k / s_k) - w_u mean(clip(a, -1, 1)^2) (:func:`auv_gym.envs.reward.rewards`)."""
    a = jnp.clip(action, -1.0, 1.0)
    return 1.0 - (jnp.sum(params.reward_weights * jnp.tanh(norms / params.reward_scales))
                  + params.effort_weight * jnp.mean(a * a))  # fmt: skip


def termination_reason(x, norms):
    """0 (running), 1 (non-finite state), 2 (position error over 5 m), 3 (angular velocity error over
    10 rad/s): :func:`auv_gym.envs.core._terminations`."""
    finite = jnp.all(jnp.isfinite(x))
    return jnp.where(~finite, 1, jnp.where(~(norms[0] <= MAX_POSITION_ERROR), 2,
                                           jnp.where(~(norms[3] <= MAX_ANGULAR_VELOCITY_ERROR), 3, 0)))  # fmt: skip


# --------------------------------------------------------------------------- the env


class TrackingEnv:
    """A thesis mission as a functional env (gymnax's ``Environment`` API; see the module docstring).

    Args:
        env_id: ``"AUVHeave-v0"``, ``"AUVSurge-v0"``, ``"AUVSurvey-v0"``, ``"AUVAttitude-v0"`` (or a
            mission name).
        control_dt: control interval (s), a whole multiple of sim_dt (static, as the next three).
        sim_dt: integration step (s).
        integrator: integrator name (``rkcg4`` by default).
        duration: the mission's length (s; default the mission's): the phase's denominator and the
            episode's length, ``max_episode_steps = duration / control_dt``.
        vehicle: ``"odin"`` or ``"bluerov2-heavy"`` (default: the id's registered one, else ODIN).
        action_mode: ``"direct"`` or ``"thrusters"`` (default: the id's registered one, else direct).

    Static (Python) attributes: ``mission``, ``vehicle``, ``action_mode``, ``attitude_only``,
    ``n_sub``, ``obs_dim``, ``action_dim``, ``fields``, ``obs_low`` / ``obs_high`` (the Gymnasium
    observation bounds).
    """

    def __init__(self, env_id: str, control_dt: float = DEFAULT_CONTROL_DT, sim_dt: float = 0.01,
                 integrator: str = "rkcg4", duration: float | None = None, vehicle: str | None = None,
                 action_mode: str | None = None):  # fmt: skip
        entry = env_entry(env_id)
        if entry.mission is None and type(self) is TrackingEnv:
            raise ValueError(f"{entry.env_id} draws its references: use auv_gym.jax.make (a TrackEnv)")
        if entry.initial_error != "random":
            raise ValueError(f"auv_gym.jax has no twin of {entry.env_id} yet (its {entry.initial_error!r} initial "
                             "errors); choose a thesis mission, a BlueROV2 id or AUVTrack-v0")  # fmt: skip
        registered = dict(entry.options)
        self.env_id = entry.env_id
        self.vehicle = get_vehicle(registered.get("vehicle", "odin") if vehicle is None else vehicle)
        self.action_mode = choice(registered.get("action_mode", "direct") if action_mode is None else action_mode,
                                  "action_mode", ACTION_MODES)  # fmt: skip
        self.mission = fly(self._base_mission(entry), self.vehicle)
        self.attitude_only = self.mission.attitude_only
        self.control_dt = positive_number(control_dt, "control_dt", "s")
        self.sim_dt = positive_number(sim_dt, "sim_dt", "s")
        n_sub = round(self.control_dt / self.sim_dt)
        if n_sub < 1 or abs(n_sub * self.sim_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise ValueError(f"control_dt ({control_dt}) must be a whole multiple of sim_dt ({sim_dt})")
        self.n_sub = int(n_sub)
        method = get_integrator(integrator)
        if method.attitude_only and not self.attitude_only:
            raise ValueError(f"integrator {integrator!r} integrates only the attitude-only plant (AUVAttitude-v0)")
        self.integrator = method.name
        self.duration = self._duration(duration)
        self.fields = self._fields()
        self.obs_dim = sum(f[1] for f in self.fields)
        self.obs_low, self.obs_high = observation_bounds(self.fields)
        limits = self.vehicle.limits()  # ODIN: FORCE_LIMIT and TORQUE_LIMIT, as the Gymnasium envs
        self.action_scale = limits[3:] if self.attitude_only else limits
        self.thrusters = Thrusters.from_set(self.vehicle.thrusters) if self.action_mode == "thrusters" else None
        self.action_dim = self.vehicle.thrusters.n if self.thrusters is not None else self.action_scale.size
        self.reference = self._reference_function()
        self.sampler = InitialErrorSampler(self.attitude_only)
        self.max_episode_steps = max(1, int(round(self.duration / self.control_dt)))

    # The parts TrackEnv replaces: where the mission, its reference, duration and fields come from.

    def _base_mission(self, entry):
        return get_mission(entry.mission)

    def _duration(self, duration):
        return self.mission.duration if duration is None else positive_number(duration, "duration", "s")

    def _fields(self):
        return SO3_FIELDS if self.attitude_only else SE3_FIELDS

    def _reference_function(self):
        return reference_function(self.mission.reference)

    def reference_at(self, state: EnvState, t):
        """The packed reference row (24,) of ``state``'s episode at time ``t`` (s)."""
        return self.reference(t)

    def episode_duration(self, state: EnvState):
        """The episode's duration (s): the phase's denominator."""
        return self.duration

    def truncation_step(self, state: EnvState, params: EnvParams):
        """The control step at which ``state``'s episode is truncated."""
        return params.max_steps_in_episode

    def extra_observation(self, state: EnvState, t) -> dict:
        """Values of observation fields beyond the thesis envs' (none here; the track env's preview)."""
        return {}

    @property
    def name(self) -> str:
        """The env id (gymnax's ``env.name``)."""
        return self.env_id

    @property
    def num_actions(self) -> int:
        """The action dimension (gymnax's ``env.num_actions``)."""
        return self.action_dim

    @property
    def default_params(self) -> EnvParams:
        """The Gymnasium env's parameters: the mission's vehicle, the reward's weights, the TimeLimit."""
        weights = reward_module.SO3_REWARD if self.attitude_only else reward_module.SE3_REWARD
        w, s = weights.arrays()
        return EnvParams(Vehicle.from_params(self.mission.params), jnp.asarray(w), jnp.asarray(s),
                         jnp.asarray(weights.effort), jnp.asarray(self.max_episode_steps), self.thrusters)  # fmt: skip

    # ------------------------------------------------------------------ reset

    def state_from_errors(self, x, Q, v, omega, ref=None) -> jax.Array:
        """The packed state at t = 0 with tracking errors (x, Q, v, omega) about the reference row ``ref``
        at t = 0 (default the mission's), as :func:`auv_gym.missions.state_from_errors` builds it."""
        ref = self.reference(jnp.asarray(0.0)) if ref is None else ref
        if self.attitude_only:
            x, v = jnp.zeros(3), jnp.zeros(3)
        Rr = ref[3:12].reshape(3, 3)
        nu_t = ref[12:15] + cross(ref[15:18], x)
        nu = jnp.zeros(3) if self.attitude_only else v + Q.T @ nu_t
        return jnp.concatenate([ref[0:3] + Rr @ x, (Rr @ Q).reshape(9), nu, omega + Q.T @ ref[15:18]])

    def sample_errors(self, key) -> dict:
        """Random initial errors from the Gymnasium envs' default distribution
        (:class:`auv_gym.envs.initial_errors.InitialErrorSampler`), drawn with JAX's generator."""
        s = self.sampler
        k_axis, k_angle, k_dir, k_r, k_v, k_w = jax.random.split(key, 6)
        axis = jax.random.normal(k_axis, (3,))
        axis = axis / jnp.linalg.norm(axis)
        Q = so3_exp(axis * jax.random.uniform(k_angle, (), minval=0.0, maxval=s.max_angle))
        direction = jax.random.normal(k_dir, (3,))
        direction = direction / jnp.linalg.norm(direction)
        x = direction * s.position_radius * jax.random.uniform(k_r, ()) ** (1 / 3)
        v = jax.random.uniform(k_v, (3,), minval=-s.velocity, maxval=s.velocity)
        omega = jax.random.uniform(k_w, (3,), minval=-s.angular_velocity, maxval=s.angular_velocity)
        if self.attitude_only:
            x, v = jnp.zeros(3), jnp.zeros(3)
        return {"x": x, "Q": Q, "v": v, "omega": omega}

    def reset_env(self, key, params: EnvParams):
        """A new episode from random initial errors (:meth:`sample_errors`): (obs, state)."""
        e = self.sample_errors(key)
        return self.reset_to_state(self.state_from_errors(e["x"], e["Q"], e["v"], e["omega"]))

    def reset(self, key, params: EnvParams | None = None):
        """gymnax's ``reset(key, params) -> (obs, state)``."""
        return self.reset_env(key, self.default_params if params is None else params)

    def reset_to_state(self, x, reference: DrawnReference | None = None):
        """A new episode from the packed state ``x`` (18,) at t = 0, thrusters at rest: (obs, state).
        ``reference``: the episode's (:class:`TrackEnv` only)."""
        x = jnp.asarray(x)
        thrust = None if self.thrusters is None else jnp.zeros(self.action_dim, x.dtype)
        state = EnvState(x, jnp.asarray(0, jnp.int32), jnp.zeros(6, x.dtype), thrust, reference)
        return self.get_obs(state), state

    def reset_to_errors(self, errors="thesis"):
        """A new episode from given initial errors: ``"thesis"`` or a dict of x, Q, v, omega, parsed and
        checked as the Gymnasium env's ``reset(options={"initial_error": ...})`` does
        (:func:`auv_gym.missions.parse_initial_errors`): (obs, state). Not traceable (it validates)."""
        e = parse_initial_errors(errors, self.mission)
        return self.reset_to_state(self.state_from_errors(*(jnp.asarray(e[k]) for k in ("x", "Q", "v", "omega"))))

    # ------------------------------------------------------------------ step

    def _evaluate(self, state):
        t = state.steps * self.control_dt
        ref = self.reference_at(state, t)
        err = tracking_errors(state.x, ref, self.attitude_only)
        return t, ref, err

    def _observe(self, state, t, ref, err):
        phase = jnp.minimum(t / self.episode_duration(state), 1.0)
        return observation(err, ref, phase, self.fields, self.extra_observation(state, t))

    def get_obs(self, state: EnvState, params: EnvParams | None = None):
        """The observation of ``state`` (float32, the Gymnasium env's layout); ``params`` is not read
        (gymnax's signature)."""
        t, ref, err = self._evaluate(state)
        return self._observe(state, t, ref, err)

    def inputs(self, action):
        """Body force and torque (N, Nm) of a wrench action (direct mode): clipped to [-1, 1] and scaled
        by the actuator limits."""
        u = jnp.clip(action, -1.0, 1.0) * self.action_scale
        if self.attitude_only:
            return jnp.zeros(3, u.dtype), u
        return u[:3], u[3:]

    def step_env(self, key, state: EnvState, action, params: EnvParams):
        """One control step without the automatic reset: (obs, state, reward, done, info). In thruster
        mode the info also holds ``thrust`` (n,), what each thruster delivered (N), and ``saturated`` (n,),
        as the Gymnasium env's."""
        del key  # the nominal world draws nothing
        extra, thrust = {}, state.thrust
        if self.thrusters is None:
            force, torque = self.inputs(action)
        else:  # the lag over the control interval, from the step's start time (the failure table's clock)
            out = thruster_wrench(state.thrust, action, self.control_dt, params.thrusters,
                                  state.steps * self.control_dt, self.attitude_only)  # fmt: skip
            force, torque, thrust = out.force, out.torque, out.thrust
            extra = {"thrust": out.delivered, "saturated": out.saturated}
        x = step(state.x, force, torque, self.sim_dt, self.integrator, params.vehicle,
                 attitude_only=self.attitude_only, n_steps=self.n_sub)  # fmt: skip
        state = EnvState(x, state.steps + 1, jnp.concatenate([force, torque]), thrust, state.reference)
        t, ref, err = self._evaluate(state)
        norms = error_norms(err)
        obs = self._observe(state, t, ref, err)
        r = reward(norms, action, params)
        reason = termination_reason(x, norms)
        terminated, truncated = reason != 0, state.steps >= self.truncation_step(state, params)
        info = {"t": t, "position_error": norms[0], "attitude_error": norms[1], "velocity_error": norms[2],
                "angular_velocity_error": norms[3], "control": state.control, "terminated": terminated,
                "truncated": truncated, "reason": reason, "discount": 1.0 - terminated.astype(r.dtype),
                **extra}  # fmt: skip
        return obs, state, r, terminated | truncated, info

    def step(self, key, state: EnvState, action, params: EnvParams | None = None):
        """gymnax's ``step(key, state, action, params) -> (obs, state, reward, done, info)``: a finished
        episode (terminated or truncated) is replaced by a new one from random initial errors, and the
        returned obs is the new episode's first (the finished one's is in ``info["final_obs"]``)."""
        params = self.default_params if params is None else params
        key_step, key_reset = jax.random.split(key)
        obs_st, state_st, r, done, info = self.step_env(key_step, state, action, params)
        obs_re, state_re = self.reset_env(key_reset, params)
        state = jax.tree_util.tree_map(lambda a, b: jnp.where(done, a, b), state_re, state_st)
        info = dict(info, final_obs=obs_st)
        return jnp.where(done, obs_re, obs_st), state, r, done, info


class TrackEnv(TrackingEnv):
    """``AUVTrack-v0`` as a functional env: a reference drawn per episode, its preview in the observation.

    The references are :mod:`auv_gym.trajectories`' (docs/track.md), carried in the state as a
    :class:`DrawnReference` and evaluated in JAX (:func:`drawn_reference`). Drawing one takes a
    feasibility check on a 0.01 s grid (numpy), which is not traced: :meth:`reset` draws instead from a
    bank of ``bank_size`` train-split references drawn once with ``np.random.default_rng(bank_seed)``
    (``params.references``; replace it to train on others, e.g. :meth:`reference_bank` with another
    seed). To reproduce a Gymnasium episode exactly (a seed, or a test-split episode), reset that env
    and copy it: :meth:`reset_like`.

    Args:
        env_id: ``"AUVTrack-v0"``.
        difficulty: ``"segments"``, ``"smooth"`` or ``"mixed"`` (the Gymnasium env's).
        preview_horizons: the preview's horizons (s), default (0.5, 1, 2).
        bank_size: references in the default bank (>= 1; 10 ms of numpy each).
        bank_seed: the bank's seed.
        **kwargs (object): :class:`TrackingEnv`'s (control_dt, sim_dt, integrator, vehicle, action_mode);
            ``duration`` is refused, as in the Gymnasium env (each reference brings its own).

    An episode is truncated at the first control step at or after its reference's end (or at the
    TimeLimit's 1200 steps, 60 s, whichever is first), and its phase is t / the reference's duration.
    """

    def __init__(self, env_id: str = "AUVTrack-v0", difficulty: str = "mixed", preview_horizons: tuple | None = None,
                 bank_size: int = 256, bank_seed: int = 0, **kwargs):  # fmt: skip
        from ..envs.track import DEFAULT_PREVIEW, _preview_horizons
        from ..trajectories import DIFFICULTIES

        if kwargs.get("duration") is not None:
            raise ValueError("duration: AUVTrack-v0 draws each episode's duration with its reference (20-60 s)")
        self.difficulty = choice(difficulty, "difficulty", DIFFICULTIES)
        self.preview = _preview_horizons(DEFAULT_PREVIEW if preview_horizons is None else preview_horizons)
        if isinstance(bank_size, bool) or not isinstance(bank_size, int | np.integer) or bank_size < 1:
            raise ValueError(f"bank_size must be an integer >= 1, got {bank_size!r}")
        self.bank_size, self.bank_seed = int(bank_size), bank_seed
        super().__init__(env_id, **kwargs)
        self._default_params = None

    def _base_mission(self, entry):
        from ..trajectories import ReferenceBatch

        if entry.mission is not None or entry.core_factory != "auv_gym.envs.track:make_track_core":
            raise ValueError(f"TrackEnv is AUVTrack-v0's twin, not {entry.env_id}'s")
        return ReferenceBatch(1, self.difficulty).missions[0]  # ODIN, the surge gains and thesis errors

    def _duration(self, duration):
        return env_entry(self.env_id).max_duration  # the longest reference: the TimeLimit's 1200 steps

    def _fields(self):
        return SE3_FIELDS[:-1] + preview_fields(self.preview) + SE3_FIELDS[-1:]

    def _reference_function(self):
        return None  # the reference is the state's

    def reference_at(self, state, t):
        return drawn_reference(t, state.reference)

    def episode_duration(self, state):
        return state.reference.duration

    def truncation_step(self, state, params):
        """The first control step at or after the reference's end (as the Gymnasium core's), at most the TimeLimit."""
        end = jnp.ceil(state.reference.duration / self.control_dt - 1e-9).astype(jnp.int32)
        return jnp.minimum(end, params.max_steps_in_episode)

    def extra_observation(self, state, t):
        """The preview: for each horizon h, R^T (b_r(t + h) - b) clipped to 10 m and R^T R_r(t + h) clipped
        to [-1, 1] (:func:`auv_gym.envs.core._preview`)."""
        R, b = rotation(state.x), state.x[0:3]
        out = {}
        for h in self.preview:
            ref = drawn_reference(t + h, state.reference)
            out[f"b_r+{h:g}s"] = jnp.clip(R.T @ (ref[0:3] - b), -PREVIEW_POSITION_BOUND, PREVIEW_POSITION_BOUND)
            out[f"R_r+{h:g}s"] = jnp.clip(R.T @ ref[3:12].reshape(3, 3), -1.0, 1.0).reshape(9)
        return out

    def reference_bank(self, count: int, seed=0) -> DrawnReference:
        """``count`` train-split references of the env's difficulty drawn with ``np.random.default_rng(seed)``
        (:func:`auv_gym.trajectories.draw_reference`), stacked along a leading axis."""
        from ..trajectories import draw_reference

        rng = np.random.default_rng(seed)
        rows = [DrawnReference.from_drawn(draw_reference(rng, self.difficulty)) for _ in range(int(count))]
        return jax.tree_util.tree_map(lambda *a: np.stack(a), *rows)

    @property
    def default_params(self) -> EnvParams:
        """:meth:`TrackingEnv.default_params` with the bank of references (drawn at the first call)."""
        if self._default_params is None:
            bank = self.reference_bank(self.bank_size, self.bank_seed)
            self._default_params = super().default_params._replace(references=bank)
        return self._default_params

    def reset_env(self, key, params: EnvParams):
        """A new episode: a reference picked uniformly from ``params.references``, then random initial
        errors about it (:meth:`sample_errors`): (obs, state)."""
        k_ref, k_err = jax.random.split(key)
        bank = params.references
        index = jax.random.randint(k_ref, (), 0, bank.duration.shape[0])
        reference = jax.tree_util.tree_map(lambda a: jnp.asarray(a)[index], bank)
        e = self.sample_errors(k_err)
        ref0 = drawn_reference(jnp.asarray(0.0), reference)
        return self.reset_to_state(self.state_from_errors(e["x"], e["Q"], e["v"], e["omega"], ref0), reference)

    def reset_to_errors(self, errors="thesis", reference=None):
        """A new episode from given initial errors about ``reference`` (an
        :class:`auv_gym.trajectories.DrawnReference` or a :class:`DrawnReference`; default the bank's
        first): (obs, state). Not traceable (it validates)."""
        e = parse_initial_errors(errors, self.mission)
        if reference is None:
            reference = jax.tree_util.tree_map(lambda a: a[0], self.default_params.references)
        elif not isinstance(reference, DrawnReference):
            reference = DrawnReference.from_drawn(reference)
        ref0 = drawn_reference(jnp.asarray(0.0), reference)
        x = self.state_from_errors(*(jnp.asarray(e[k]) for k in ("x", "Q", "v", "omega")), ref0)
        return self.reset_to_state(x, reference)

    def reset_to_state(self, x, reference: DrawnReference | None = None):
        if reference is None:
            raise ValueError("reference: a TrackEnv episode needs its DrawnReference (see reset_like)")
        return super().reset_to_state(x, jax.tree_util.tree_map(jnp.asarray, reference))

    def reset_like(self, gym_env):
        """The episode a Gymnasium ``AUVTrack-v0`` env (single, just reset) is playing: its state and its
        drawn reference, whatever its seed or split: (obs, state)."""
        core = gym_env.unwrapped.core
        if core.references is None:
            raise ValueError("gym_env must be an AUVTrack-v0 env (it draws its references)")
        if int(core.steps[0]) != 0:
            raise ValueError("gym_env must have just been reset (its episode at t = 0)")
        return self.reset_to_state(jnp.asarray(core.sim.get_state()[0]),
                                   DrawnReference.from_drawn(core.references.drawn[0]))  # fmt: skip


def make(env_id: str, **kwargs):
    """``env, params = make("AUVHeave-v0")``, as ``gymnax.make``: the functional env and its default
    parameters. ``kwargs``: :class:`TrackingEnv`'s (control_dt, sim_dt, integrator, duration, vehicle,
    action_mode), or for ``"AUVTrack-v0"`` :class:`TrackEnv`'s (also difficulty, preview_horizons,
    bank_size, bank_seed). ``make("BlueROV2Heave-v0")`` flies the BlueROV2 Heavy on its thrusters, as
    the registered Gymnasium id does."""
    if env_entry(env_id).mission is None:
        env = TrackEnv(env_id, **kwargs)
    else:
        env = TrackingEnv(env_id, **kwargs)
    return env, env.default_params
