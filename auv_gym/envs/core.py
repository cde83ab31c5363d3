"""The batched core shared by the single env, the native vector env and the SB3 VecEnv.

One :class:`TrackingCore` holds N vehicles on one mission: the :class:`~auv_gym.Simulator`, each
vehicle's clock, random generator and episode counters, and the compiled observation/reward
kernel. The three front ends only translate its arrays into their APIs, so they produce the same
trajectories by construction.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .. import so3
from ..disturbances import DisturbanceState, scaled
from ..disturbances import resolve as resolve_disturbances
from ..missions import Mission, get_mission, initial_state, parse_initial_errors
from ..references import REF_SIZE, unpack
from ..simulator import Simulator
from ..so3 import log3
from ..validation import choice, nonnegative_number, positive_int, positive_number
from . import reward as reward_module

FORCE_LIMIT = 150.0  # N per body axis (docs/model.md)
TORQUE_LIMIT = 60.0  # Nm per body axis

# Divergence bounds: beyond these an episode terminates (the controllers never get near them).
MAX_POSITION_ERROR = 5.0  # m
MAX_ANGULAR_VELOCITY_ERROR = 10.0  # rad/s

# Observation fields, in order: (name, size, bound, meaning). This table is the one description of the
# layout: the observation space, the env docstrings, the policies' parsers and the compiled kernel's
# write offsets (kernel_offsets) are all derived from it. Both layouts hold exactly what the geometric
# law needs (see auv_gym.control.geometric_control_from_errors). The bounds are loose physical limits:
# episodes terminate well inside them (position error 5 m, angular velocity error 10 rad/s) and ODIN's
# drag caps its speed near 0.8 m/s at full thrust; Q and g are clipped to [-1, 1] entry-wise (an
# additive integrator, rk4, lets R drift off SO(3) by round-off).
SE3_FIELDS = (
    ("x", 3, 10.0, "position error R_r^T (b - b_r), m"),
    ("Q", 9, 1.0, "attitude error R_r^T R, row-major"),
    ("v", 3, 10.0, "translational velocity error nu - Q^T (nu_r + Omega_r x x), m/s"),
    ("omega", 3, 20.0, "angular velocity error Omega - Q^T Omega_r, rad/s"),
    ("g", 3, 1.0, "gravity direction in the body frame R^T e3"),
    ("nu_r", 3, 10.0, "reference body velocity, m/s"),
    ("Omega_r", 3, 10.0, "reference body angular velocity, rad/s"),
    ("dnu_r", 3, 10.0, "reference body acceleration, m/s^2"),
    ("dOmega_r", 3, 10.0, "reference angular acceleration, rad/s^2"),
    ("phase", 1, 1.0, "min(t / mission duration, 1): mission progress, 1 once the reference holds"),
)
SO3_FIELDS = tuple(f for f in SE3_FIELDS if f[0] not in ("x", "v", "nu_r", "dnu_r"))

KERNEL_FIELDS = ("x", "Q", "v", "omega", "g", "nu_r", "Omega_r", "dnu_r", "dOmega_r", "phase")
"""The fields the observation kernel computes, in the order of :func:`kernel_offsets`."""


def kernel_offsets(fields) -> np.ndarray:
    """Where the kernel writes each of :data:`KERNEL_FIELDS` in an observation row laid out by
    ``fields`` (-1: not in this layout), as an int64 (10,) array."""
    slices = field_slices(fields)
    return np.array([slices[name].start if name in slices else -1 for name in KERNEL_FIELDS], dtype=np.int64)


def field_slices(fields) -> dict:
    """Name -> slice into the observation vector."""
    out, i = {}, 0
    for name, size, *_ in fields:
        out[name] = slice(i, i + size)
        i += size
    return out


PREVIEW_POSITION_BOUND = 10.0
"""Bound (m) of the preview's relative positions; they are clipped to it (a reference more than 10 m
away has long terminated the episode, at 5 m of position error)."""


def preview_fields(horizons) -> tuple:
    """The observation rows of a reference preview at the future ``horizons`` (s): for each h, the
    reference's position and attitude relative to the vehicle, in the body frame."""
    rows = []
    for h in horizons:
        where = f"at t + {h:g} s relative to the vehicle"
        rows.append((f"b_r+{h:g}s", 3, PREVIEW_POSITION_BOUND, f"reference position {where}, R^T (b_r(t+h) - b), m"))
        rows.append((f"R_r+{h:g}s", 9, 1.0, f"reference attitude {where}, R^T R_r(t+h), row-major"))
    return tuple(rows)


@njit(cache=True, error_model="numpy")
def _preview(X, REF, offset, bound, obs):
    """Write R^T (b_r - b) (clipped to +-bound) and R^T R_r (clipped to [-1, 1]) of every vehicle
    (state X[n], reference row REF[n]) at obs[n, offset:offset + 12]."""
    for n in range(X.shape[0]):
        x, r, o = X[n], REF[n], obs[n]
        d0, d1, d2 = r[0] - x[0], r[1] - x[1], r[2] - x[2]
        for i in range(3):
            p = x[3 + i] * d0 + x[6 + i] * d1 + x[9 + i] * d2
            o[offset + i] = min(max(p, -bound), bound)
            for j in range(3):
                q = x[3 + i] * r[3 + j] + x[6 + i] * r[6 + j] + x[9 + i] * r[9 + j]
                o[offset + 3 + 3 * i + j] = min(max(q, -1.0), 1.0)


def observation_bounds(fields) -> tuple[np.ndarray, np.ndarray]:
    """(low, high) float32 arrays of the observation space."""
    high = np.concatenate([np.full(size, bound) for _, size, bound, _ in fields]).astype(np.float32)
    low = -high
    low[-1] = 0.0  # phase
    return low, high


@njit(cache=True, error_model="numpy")
def _observe(X, REF, phase, offsets, obs, err):
    """Observation rows (float32, fields at ``offsets``: see :func:`kernel_offsets`) and error norms
    (|x|, |log Q|, |v|, |omega|) of every vehicle. Without an ``x`` field (the attitude layout) the
    position error is taken as zero, as the attitude-only plant has no translation."""
    Q = np.empty((3, 3))
    w = np.empty(3)
    v = np.empty(3)
    om = np.empty(3)
    with_position = offsets[0] >= 0
    for n in range(X.shape[0]):
        x, r, o = X[n], REF[n], obs[n]
        for i in range(3):
            for j in range(3):  # Q = R_r^T R
                Q[i, j] = r[3 + i] * x[3 + j] + r[6 + i] * x[6 + j] + r[9 + i] * x[9 + j]
        e0 = e1 = e2 = 0.0
        if with_position:  # R_r^T (b - b_r)
            d0, d1, d2 = x[0] - r[0], x[1] - r[1], x[2] - r[2]
            e0 = r[3] * d0 + r[6] * d1 + r[9] * d2
            e1 = r[4] * d0 + r[7] * d1 + r[10] * d2
            e2 = r[5] * d0 + r[8] * d1 + r[11] * d2
        # nu_t = nu_r + Omega_r x x, then v = nu - Q^T nu_t, omega = Omega - Q^T Omega_r
        t0 = r[12] + r[16] * e2 - r[17] * e1
        t1 = r[13] + r[17] * e0 - r[15] * e2
        t2 = r[14] + r[15] * e1 - r[16] * e0
        for j in range(3):
            v[j] = x[12 + j] - (Q[0, j] * t0 + Q[1, j] * t1 + Q[2, j] * t2)
            om[j] = x[15 + j] - (Q[0, j] * r[15] + Q[1, j] * r[16] + Q[2, j] * r[17])
        if offsets[0] >= 0:
            o[offsets[0]], o[offsets[0] + 1], o[offsets[0] + 2] = e0, e1, e2
        for i in range(3):
            for j in range(3):
                o[offsets[1] + 3 * i + j] = min(max(Q[i, j], -1.0), 1.0)
        for j in range(3):
            if offsets[2] >= 0:
                o[offsets[2] + j] = v[j]
            o[offsets[3] + j] = om[j]
            o[offsets[4] + j] = min(max(x[9 + j], -1.0), 1.0)  # g = R^T e3: the third row of R
            for k, ref_at in ((5, 12), (6, 15), (7, 18), (8, 21)):  # nu_r, Omega_r, dnu_r, dOmega_r
                if offsets[k] >= 0:
                    o[offsets[k] + j] = r[ref_at + j]
        o[offsets[9]] = phase[n]
        log3(Q, w)
        err[n, 0] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
        err[n, 1] = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        err[n, 2] = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        err[n, 3] = math.sqrt(om[0] * om[0] + om[1] * om[1] + om[2] * om[2])


@njit(cache=True, error_model="numpy")
def _actions_to_inputs(a, scale, attitude_only, force, torque):
    """Clip actions to [-1, 1], scale to N / Nm into force and torque. False (nothing written) if an
    action is not finite."""
    for n in range(a.shape[0]):
        for j in range(a.shape[1]):
            if not math.isfinite(a[n, j]):
                return False
    for n in range(a.shape[0]):
        for j in range(a.shape[1]):
            u = min(max(a[n, j], -1.0), 1.0) * scale[j]
            if attitude_only:
                torque[n, j] = u
            elif j < 3:
                force[n, j] = u
            else:
                torque[n, j - 3] = u
    return True


# Termination reason codes of _rewards_and_terminations.
REASONS = ("", "non-finite state", f"position error over {MAX_POSITION_ERROR} m",
           f"angular velocity error over {MAX_ANGULAR_VELOCITY_ERROR} rad/s")  # fmt: skip


@njit(cache=True, error_model="numpy")
def _terminations(X, err, reason):
    """reason[n]: 0 (running) or the code (see REASONS) of the divergence that ends vehicle n's episode."""
    for n in range(X.shape[0]):
        code = 0
        for q in range(X.shape[1]):
            if not math.isfinite(X[n, q]):
                code = 1
        if code == 0 and not (err[n, 0] <= MAX_POSITION_ERROR):
            code = 2
        if code == 0 and not (err[n, 3] <= MAX_ANGULAR_VELOCITY_ERROR):
            code = 3
        reason[n] = code


class InitialErrorSampler:
    """The default ``"random"`` initial-error distribution (drawn with each env's own generator).

    - attitude error: rotation about a uniformly random axis by an angle uniform in [0, 75 deg]
      (the thesis' Q(0) is a 60.4 deg rotation);
    - position error (SE(3) missions): uniform in a ball of radius 0.15 m;
    - velocity error: each component uniform in [-0.05, 0.05] m/s (thesis: up to 0.045);
    - angular velocity error: each component uniform in [-0.3, 0.3] rad/s (thesis: up to 0.252), or
      [-0.03, 0.03] rad/s for the attitude mission (thesis: up to 0.0252).
    """

    max_angle = np.radians(75.0)
    position_radius = 0.15
    velocity = 0.05

    def __init__(self, attitude_only: bool):
        self.attitude_only = attitude_only
        self.angular_velocity = 0.03 if attitude_only else 0.3

    def __call__(self, rng: np.random.Generator) -> dict:
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        Q = so3.exp(axis * rng.uniform(0.0, self.max_angle))
        direction = rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        x = direction * self.position_radius * rng.uniform() ** (1 / 3)
        v = rng.uniform(-self.velocity, self.velocity, size=3)
        omega = rng.uniform(-self.angular_velocity, self.angular_velocity, size=3)
        if self.attitude_only:
            x, v = np.zeros(3), np.zeros(3)
        return {"x": x, "Q": Q, "v": v, "omega": omega}


INFO_KEYS = ("t", "position_error", "attitude_error", "velocity_error", "angular_velocity_error", "control")
"""The keys of every env's ``info`` (s, m, rad, m/s, rad/s, the applied (6,) force and torque in N / Nm)."""

RESET_OPTIONS = ("initial_error",)
"""The keys ``reset(options=...)`` accepts."""


class TrackingCore:
    """N vehicles tracking one mission's reference, advanced together.

    Every argument after ``mission`` is keyword-only.

    Args:
        mission (Mission | str): a :class:`~auv_gym.missions.Mission` or its name.
        num_envs (int): N, an integer >= 1.
        control_dt (float): control interval (s); the action is held over it. A whole multiple of sim_dt.
        sim_dt (float): integration step (s).
        integrator (str): integrator name (default ``rkcg4``).
        duration (float | None): the mission's length in seconds (default: the mission's); the ``phase`` field is
            ``min(t / duration, 1)`` and the reference holds its final pose after it.
        max_episode_steps (int | None): truncate each episode after this many control steps (the native vector env
            and the SB3 VecEnv, which have no TimeLimit wrapper); None (the single env): never truncate,
            Gymnasium's TimeLimit does.
        action_mode (str): ``"direct"`` (actions are the normalised force/torque) or ``"residual"`` (actions
            are added, times ``residual_scale``, to the geometric controller's normalised output, and the
            sum is saturated to [-1, 1]).
        residual_scale (float): weight of the agent's action in residual mode, in (0, 2].
        residual_gains (str | GeometricGains | dict | None): the geometric law's gains in residual mode:
            ``"tuned"`` (this package's tuned gains for the mission), ``"thesis"``, a ``GeometricGains``,
            a dict of its fields (training runs record the gains they used that way), or None (default):
            tuned where the package ships them (every thesis mission), else the thesis'.
        disturbances (str | dict | Disturbances | None): None (the thesis' world), a preset name
            (``"nominal"``, ``"ocean"``, ``"ocean-train"``), a dict of parts or an
            ``auv_gym.disturbances.Disturbances``.
        severity (float): every disturbance range times this (``auv_gym.disturbances.scaled``): 0 the
            nominal world, 1 (default) the disturbances as given, 2 twice every range; a finite number
            >= 0, and other than 1 only with ``disturbances``.
        references (auv_gym.trajectories.ReferenceBatch | None): per-vehicle references, redrawn at
            each reset (``mission`` is then ignored: each vehicle tracks its own; see
            :mod:`auv_gym.envs.track`). Each episode lasts its reference's duration: the phase is
            ``t / duration`` of that reference and the core truncates it at the first control step at or
            after its end (or at ``max_episode_steps``, whichever comes first).
        preview (tuple): future horizons (s) of a reference preview in the observation (see
            :func:`preview_fields`), default none.
    """

    def __init__(self, mission, *, num_envs=1, control_dt=0.05, sim_dt=0.01, integrator="rkcg4", duration=None,
                 max_episode_steps=None, action_mode="direct", residual_scale=0.2, residual_gains=None,
                 disturbances=None, references=None, preview=(), severity=1.0):  # fmt: skip
        self.references = references
        if references is not None:
            if references.num_envs != num_envs:
                raise ValueError(f"references holds {references.num_envs} vehicles, not num_envs={num_envs}")
            mission = references.missions[0]
        self.mission: Mission = get_mission(mission)
        self.num_envs = positive_int(num_envs, "num_envs")
        self.control_dt = positive_number(control_dt, "control_dt", "s")
        self.sim_dt = positive_number(sim_dt, "sim_dt", "s")
        n_sub = round(self.control_dt / self.sim_dt)
        if n_sub < 1 or abs(n_sub * self.sim_dt - self.control_dt) > 1e-9 * self.control_dt:
            raise ValueError(f"control_dt ({control_dt}) must be a whole multiple of sim_dt ({sim_dt})")
        self.n_sub = int(n_sub)
        self.duration = self.mission.duration if duration is None else positive_number(duration, "duration", "s")
        if self.duration < self.control_dt:
            raise ValueError(f"duration ({self.duration} s) must be at least control_dt ({self.control_dt} s)")
        self.max_episode_steps = None if max_episode_steps is None else positive_int(max_episode_steps,
                                                                                     "max_episode_steps")  # fmt: skip
        self.attitude_only = self.mission.attitude_only
        self.sim = Simulator(self.mission.params, integrator=integrator, dt=self.sim_dt, num_envs=self.num_envs,
                             attitude_only=self.attitude_only)  # fmt: skip
        self.fields = SO3_FIELDS if self.attitude_only else SE3_FIELDS
        self.preview = tuple(positive_number(h, "preview horizon", "s") for h in preview)
        if self.preview:  # before the phase, which stays last
            if self.attitude_only:
                raise ValueError("preview: the attitude-only plant has no reference preview")
            self.fields = self.fields[:-1] + preview_fields(self.preview) + self.fields[-1:]
        self._preview_offsets = [field_slices(self.fields)[f"b_r+{h:g}s"].start for h in self.preview]
        # Each vehicle's episode: the reference's duration (the phase's denominator) and the step count
        # at which it is truncated (max_episode_steps, or sooner where a drawn reference ends sooner).
        self.episode_duration = np.full(self.num_envs, self.duration)
        self.truncate_at = np.full(self.num_envs, self.max_episode_steps or np.iinfo(np.int64).max, dtype=np.int64)
        self.obs_dim = sum(f[1] for f in self.fields)
        self.slices = field_slices(self.fields)
        self.obs_low, self.obs_high = observation_bounds(self.fields)
        self._offsets = kernel_offsets(self.fields)
        self.action_dim = 3 if self.attitude_only else 6
        limits = [TORQUE_LIMIT] * 3 if self.attitude_only else [FORCE_LIMIT] * 3 + [TORQUE_LIMIT] * 3
        self.action_scale = np.array(limits)
        self.sampler = InitialErrorSampler(self.attitude_only)
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self.obs = np.zeros((self.num_envs, self.obs_dim), dtype=np.float32)
        self.err = np.zeros((self.num_envs, 4))
        self.action_mode = choice(action_mode, "action_mode", ("direct", "residual"))
        self.residual_scale = positive_number(residual_scale, "residual_scale")
        if self.residual_scale > 2:
            raise ValueError(f"residual_scale must be a number in (0, 2], got {residual_scale!r}")
        self.residual_gains = self._residual_gains(residual_gains) if action_mode == "residual" else None
        self.force = np.zeros((self.num_envs, 3))
        self.torque = np.zeros((self.num_envs, 3))
        self.severity = nonnegative_number(severity, "severity")
        if disturbances is None and self.severity != 1.0:
            raise ValueError(f"severity={severity!r} scales the disturbances, but disturbances is None; pass e.g. "
                             "disturbances='ocean'")  # fmt: skip
        self.disturbances = resolve_disturbances(scaled(disturbances, self.severity))
        self.dist = None
        if self.disturbances is not None:
            self.dist = DisturbanceState(self.disturbances, self.num_envs, self.mission.params, self.action_scale,
                                         self.control_dt, self._offsets[:5], self.obs_low, self.obs_high)  # fmt: skip
        self.reset_reports = [{} for _ in range(self.num_envs)]
        self._action_shape = (self.num_envs, self.action_dim)
        self._ref = np.empty((self.num_envs, REF_SIZE))
        self.reward = reward_module.SO3_REWARD if self.attitude_only else reward_module.SE3_REWARD
        self._reward_weights, self._reward_scales = self.reward.arrays()
        if references is None:  # drawn references are checked when drawn
            self._check_reference_bounds()

    def _residual_gains(self, residual_gains):
        from ..control import GeometricGains, has_tuned_gains, load_gains

        if residual_gains is None:
            residual_gains = "tuned" if has_tuned_gains(self.mission.gains) else "thesis"
        if isinstance(residual_gains, dict):
            return GeometricGains(**residual_gains)
        if isinstance(residual_gains, GeometricGains):
            return residual_gains
        return load_gains(self.mission.gains, residual_gains)

    def _check_reference_bounds(self) -> None:
        """Reject a mission whose reference leaves the observation bounds at some control step (the
        observation must lie in its space always); the reference holds after the duration."""
        t = np.arange(int(np.ceil(self.duration / self.control_dt)) + 1) * self.control_dt
        rows = self.mission.reference.packed(np.minimum(t, self.duration))
        for name, at in (("nu_r", 12), ("Omega_r", 15), ("dnu_r", 18), ("dOmega_r", 21)):
            if name in self.slices:
                peak = np.abs(rows[:, at : at + 3]).max()
                bound = self.obs_high[self.slices[name]][0]
                if not peak <= bound:
                    raise ValueError(f"mission: its reference's {name} reaches {peak:.3g}, over the observation "
                                     f"bound {bound:g}; slow the reference down")  # fmt: skip

    # ------------------------------------------------------------------ time and reference

    @property
    def control(self) -> np.ndarray:
        """The applied force and torque (N, 6), N and Nm."""
        return np.concatenate([self.force, self.torque], axis=1)

    @property
    def t(self) -> np.ndarray:
        """Each vehicle's time since its episode started (N,), s."""
        return self.steps * self.control_dt

    @property
    def mission_steps(self) -> int:
        """The mission's length in control steps, ``duration / control_dt`` (at least 1)."""
        return max(1, int(round(self.duration / self.control_dt)))

    def reference_rows(self, t, index: int = 0) -> np.ndarray:
        """The packed reference rows (M, 24) of vehicle ``index`` at the times ``t`` (s)."""
        if self.references is None:
            return self.mission.reference.packed(t)
        return self.references.missions[index].reference.packed(t)

    def _evaluate_reference(self, t, out, index=None) -> None:
        """out[m] = the packed reference at t[m] of every vehicle (index None) or of vehicle index[m]."""
        if self.references is None:
            self.mission.reference.evaluate_packed(t, out)
        else:
            self.references.evaluate_packed(t, out, index)

    # ------------------------------------------------------------------ reset

    def parse_reset_options(self, options) -> dict:
        """The one parser of ``reset(options=...)``: a dict with the keys of :data:`RESET_OPTIONS` (or
        None), and with per-vehicle references theirs (``split``, ``test_episode``), returned as the
        keyword arguments of :meth:`reset_one`. Raises ``ValueError`` naming the problem for anything else."""
        if options is None:
            options = {}
        if not isinstance(options, dict):
            raise ValueError(f"options must be a dict (or None), got {options!r}; e.g. {{'initial_error': 'thesis'}}")
        allowed = RESET_OPTIONS + (self.references.reset_options if self.references is not None else ())
        unknown = sorted(set(options) - set(allowed), key=str)
        if unknown:
            raise ValueError(f"unknown reset options {unknown}; allowed: {list(allowed)}")
        return dict(options) if self.references is None else self.references.parse_options(options)

    def reset_one(self, index: int, initial_error="random", **episode) -> None:
        """Start a new episode for vehicle ``index`` with the given initial errors (``"random"``: drawn
        with the vehicle's generator; else see :func:`~auv_gym.missions.parse_initial_errors`).

        With per-vehicle references, ``episode`` (``split``, ``test_episode``: see
        :meth:`auv_gym.trajectories.ReferenceBatch.reset`) chooses the reference, drawn first; without
        them (an autoreset) the vehicle goes on with its split."""
        rng, mission = self.rngs[index], self.mission
        if self.references is not None:  # on the test split the episode brings its own generator
            rng = self.references.reset(index, rng, **episode)
            mission = self.references.missions[index]
            duration = self.references.drawn[index].duration
            steps = int(np.ceil(duration / self.control_dt - 1e-9))  # the first step at or after its end
            self.episode_duration[index] = duration
            self.truncate_at[index] = min(steps, self.max_episode_steps or steps)
        elif episode:
            raise ValueError(f"unknown reset options {sorted(episode)}; allowed: {list(RESET_OPTIONS)}")
        if isinstance(initial_error, str) and initial_error == "random":
            errors = self.sampler(rng)
        else:
            errors = parse_initial_errors(initial_error, mission)
        state = initial_state(mission, errors)
        self.sim.reset(state["b"][0], state["R"][0], state["nu"][0], state["Omega"][0], index=index)
        if self.dist is not None:  # drawn after the initial errors: those match the undisturbed env's
            self.reset_reports[index] = self.dist.reset(index, self.rngs[index])
            if self.disturbances.mismatch is not None:  # (the current reaches the physics at each step)
                self.sim.set_param_rows(self.dist.param_rows[index : index + 1], index=slice(index, index + 1))
        self.steps[index] = 0
        self.force[index] = 0.0
        self.torque[index] = 0.0
        self.observe(np.array([index]))

    # ------------------------------------------------------------------ step

    def check_actions(self, actions) -> np.ndarray:
        """Actions as a float64 (N, dim) array; raises ValueError for a wrong shape or type.
        (Finiteness is checked by :meth:`step`, before anything changes.)"""
        a = actions
        if a.__class__ is not np.ndarray or a.shape != self._action_shape or a.dtype.kind != "f":
            shape = self._action_shape[1:] if self.num_envs == 1 else self._action_shape
            try:
                a = np.asarray(actions)
            except (TypeError, ValueError):
                raise ValueError(f"action must be a real array of shape {shape}") from None
            if a.dtype.kind not in "iuf":
                raise ValueError(f"action must hold real numbers (shape {shape}), got dtype {a.dtype}")
            if a.shape != self._action_shape and not (self.num_envs == 1 and a.shape == self._action_shape[1:]):
                raise ValueError(f"action must have shape {shape}, got {a.shape}")
            a = a.reshape(self._action_shape)
        return a.astype(np.float64, copy=False)

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply actions (clipped to [-1, 1], scaled to N / Nm) for control_dt, observe.

        Returns (rewards (N,), termination reason codes (N,) (0: running, see REASONS), truncated (N,)).
        Raises ValueError, with nothing changed, for a non-finite or misshapen action.
        """
        a = self.check_actions(actions)
        if self.action_mode == "residual":
            if not np.all(np.isfinite(a)):
                raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(actions).tolist()}")
            a = np.clip(self.geometric_actions() + self.residual_scale * np.clip(a, -1.0, 1.0), -1.0, 1.0)
        if not _actions_to_inputs(a, self.action_scale, self.attitude_only, self.force, self.torque):
            raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(actions).tolist()}")
        if self.dist is None:
            self.sim.step(self.force, self.torque, n_steps=self.n_sub)
        else:
            self._disturbed_step()
        self.steps += 1
        self.observe()
        rewards = np.empty(self.num_envs)
        reasons = np.empty(self.num_envs, dtype=np.int64)
        reward_module.rewards(self.err, a, self._reward_weights, self._reward_scales, self.reward.effort, rewards)
        _terminations(self.sim.state_array, self.err, reasons)
        return rewards, reasons, self.steps >= self.truncate_at

    def _disturbed_step(self) -> None:
        """Thruster lag/saturation, external force/torque and current over one control interval, for
        all vehicles at once (auv_gym.disturbances.DisturbanceState)."""
        dist = self.dist
        force, torque = dist.load(self.force, self.torque)  # self.force / torque become the applied control
        if self.disturbances.current is not None:
            self.sim.current = dist.current
        self.sim.step(force, torque, n_steps=self.n_sub)
        dist.advance()

    def geometric_actions(self) -> np.ndarray:
        """The geometric law's normalised, saturated output at the current state (N, dim) (residual mode)."""
        from ..control import geometric_control

        X = self.sim.state_array
        state = {"b": X[:, 0:3], "R": X[:, 3:12].reshape(-1, 3, 3), "nu": X[:, 12:15], "Omega": X[:, 15:18]}
        force, torque = geometric_control(state, unpack(self._ref), self.mission.params, self.residual_gains,
                                          self.attitude_only)  # fmt: skip
        u = torque if self.attitude_only else np.concatenate([force, torque], axis=1)
        return np.clip(u / self.action_scale, -1.0, 1.0)

    def _phase(self, t, index=None) -> np.ndarray:
        duration = self.episode_duration if index is None else self.episode_duration[index]
        return np.minimum(t / duration, 1.0)

    def _observe_preview(self, t, X, obs, index=None) -> None:
        """Write the preview fields of the vehicles (all, or those in ``index``) at times ``t``."""
        if not self.preview:
            return
        rows = np.empty((t.shape[0], REF_SIZE))
        for h, offset in zip(self.preview, self._preview_offsets, strict=True):
            self._evaluate_reference(t + h, rows, index)
            _preview(X, rows, offset, PREVIEW_POSITION_BOUND, obs)

    def observe(self, index=None) -> None:
        """Recompute observations and error norms (all vehicles, or those in ``index``)."""
        if index is None:
            t = self.steps * self.control_dt
            self._evaluate_reference(t, self._ref)
            _observe(self.sim.state_array, self._ref, self._phase(t), self._offsets, self.obs, self.err)
            self._observe_preview(t, self.sim.state_array, self.obs)
            if self.dist is not None:
                self.dist.add_sensor_noise(self.obs)
            return
        t = self.steps[index] * self.control_dt
        ref = np.empty((len(index), REF_SIZE))
        self._evaluate_reference(t, ref, index)
        obs = np.empty((len(index), self.obs_dim), dtype=np.float32)
        err = np.empty((len(index), 4))
        X = self.sim.state_array[index]
        _observe(X, ref, self._phase(t, index), self._offsets, obs, err)
        self._observe_preview(t, X, obs, index)
        if self.dist is not None:
            self.dist.add_sensor_noise(obs, index)
        self.obs[index], self.err[index], self._ref[index] = obs, err, ref

    # ------------------------------------------------------------------ views

    def state(self, index: int) -> dict:
        """Vehicle ``index``'s state: b (3,), R (3, 3), nu (3,), Omega (3,) (copies)."""
        x = self.sim.state_array[index]
        return {"b": x[0:3].copy(), "R": x[3:12].reshape(3, 3).copy(), "nu": x[12:15].copy(), "Omega": x[15:18].copy()}

    def info_columns(self) -> dict:
        """The one construction of the envs' info: each of :data:`INFO_KEYS` as an array over vehicles
        (t (N,), the four error norms (N,), control (N, 6)); the front ends slice it."""
        columns = {"t": self.t.astype(np.float64)}
        for k, key in enumerate(INFO_KEYS[1:5]):
            columns[key] = self.err[:, k].copy()
        columns["control"] = self.control
        return columns

    def infos(self) -> list[dict]:
        """:meth:`info_columns` split into one dict per vehicle (SB3 asks for a list every step)."""
        columns = self.info_columns()
        scalars = [columns[key].tolist() for key in INFO_KEYS[:5]]
        control = columns["control"]
        return [{**dict(zip(INFO_KEYS[:5], row, strict=True)), "control": control[i]}
                for i, row in enumerate(zip(*scalars, strict=True))]  # fmt: skip

    def info(self, index: int) -> dict:
        """Vehicle ``index``'s info (see :data:`INFO_KEYS`)."""
        columns = self.info_columns()
        out = {key: float(columns[key][index]) for key in INFO_KEYS[:5]}
        out["control"] = columns["control"][index]
        return out
