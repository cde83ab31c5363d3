"""The batched core shared by the single env, the native vector env and the SB3 VecEnv.

One :class:`TrackingCore` holds N vehicles on one mission: the :class:`~auv_gym.Simulator`, each
vehicle's clock, random generator and episode counters, and the compiled observation/reward
kernel. The three front ends only translate its arrays into their APIs, so they produce the same
trajectories by construction.
"""

from __future__ import annotations

import functools
import math
import types
from collections.abc import Sequence

import numpy as np
from numba import njit

from ..disturbances import DisturbanceState, scaled, sensors_of
from ..disturbances import resolve as resolve_disturbances
from ..estimator import position_attitude_deviations
from ..missions import Mission, get_mission, initial_state, packed_initial_state, parse_initial_errors
from ..missions import compiled_state_orders as compiled_initial_states
from ..references import REF_SIZE, unpack
from ..sensors import SEED_WORDS
from ..simulator import Simulator
from ..so3 import log3
from ..state import unpack_states
from ..thrusters import allocate
from ..trajectories import _batch_eval
from ..validation import choice, nonnegative_number, positive_int, positive_number, read_only, real_array
from ..vehicles import fly, get_vehicle
from . import reward as reward_module
from .actuation import ThrusterState
from .initial_errors import INITIAL_ERROR_KINDS, InitialErrorSampler
from .options import env_options, options_doc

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
def _observe(X, REF, phase, offsets, obs, err, write_obs=True, write_err=True):
    """Observation rows (float32, fields at ``offsets``: see :func:`kernel_offsets`) and error norms
    (|x|, |log Q|, |v|, |omega|) of every vehicle. Without an ``x`` field (the attitude layout) the
    position error is taken as zero, as the attitude-only plant has no translation. ``write_obs=False``
    leaves obs alone, ``write_err=False`` err (the estimated observation wants the estimate's rows and
    the truth's norms: run-time flags, as cheap as constants here; a per-vehicle helper called from two
    loops measured 1.45x slower, likely for the reference counting of its scratch arrays)."""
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
        if write_obs:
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
        if write_err:
            log3(Q, w)
            err[n, 0] = math.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
            err[n, 1] = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
            err[n, 2] = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
            err[n, 3] = math.sqrt(om[0] * om[0] + om[1] * om[1] + om[2] * om[2])


@njit(cache=True, error_model="numpy")
def _observe_into(index, t, X, REF, duration, offsets, obs_all, err_all, ref_all):
    """:func:`_observe` of the vehicles ``index`` (states X, references REF, times t: one row each, in
    that order), written into their rows of obs_all, err_all and ref_all; the phase is min(t / duration,
    1) as numpy computes it (NaN kept)."""
    k = index.shape[0]
    phase = np.empty(k)
    for m in range(k):
        p = t[m] / duration[index[m]]
        phase[m] = 1.0 if p > 1.0 else p
    obs = np.empty((k, obs_all.shape[1]), dtype=np.float32)
    err = np.empty((k, 4))
    _observe(X, REF, phase, offsets, obs, err)
    for m in range(k):
        obs_all[index[m], :] = obs[m]
        err_all[index[m], :] = err[m]
        ref_all[index[m], :] = REF[m]


@njit(cache=True, error_model="numpy")
def _restart_into(index, X, REF, duration, offsets, obs_all, err_all, ref_all, steps, force, torque):
    """The restarted vehicles ``index`` (states X, references at t = 0 REF: one row each): their step
    counters and applied control zeroed, and observed at t = 0 (:func:`_observe_into`)."""
    for m in range(index.shape[0]):
        steps[index[m]] = 0
        force[index[m], :] = 0.0
        torque[index[m], :] = 0.0
    _observe_into(index, np.zeros(index.shape[0]), X, REF, duration, offsets, obs_all, err_all, ref_all)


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


_FUSED_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
"""The action dtypes :meth:`TrackingCore.step_one` hands its compiled step as given."""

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


@njit(cache=True, error_model="numpy")
def _observe_estimates(X, X_hat, REF, t, duration, offsets, low, high, P, obs, err, est):
    """``observation="estimated"`` in one compiled call (true states X, estimates X_hat (k, 18),
    references REF at their times t (k,), episode durations ``duration`` (k,), stored covariance rows
    P (k, 15, :data:`auv_gym.estimator.ROW_WIDTH`)): the error norms ``err`` from the true states
    (reward, termination, info), the observation rows ``obs`` from the estimates, clipped to
    [low, high] (an estimate may be off by more than the truth's termination bounds allow), and the
    estimate's errors ``est`` (k, 6): |b - b_hat|, the angle of R_hat^T R, |nu - nu_hat|,
    |Omega - Omega_hat|, then the filter's position and attitude standard deviations. The phase is
    min(t / duration, 1) as numpy computes it (NaN kept), the clip as np.clip's (NaN kept)."""
    k = X.shape[0]
    phase = np.empty(k)
    for n in range(k):
        p = t[n] / duration[n]
        phase[n] = 1.0 if p > 1.0 else p
    _observe(X, REF, phase, offsets, obs, err, False, True)
    _observe(X_hat, REF, phase, offsets, obs, err, True, False)
    E = np.empty((3, 3))
    w = np.empty(3)
    for n in range(k):
        x, y, o = X[n], X_hat[n], obs[n]
        for q in range(o.shape[0]):  # selects, not branches
            value = o[q]
            value = low[q] if value < low[q] else value
            o[q] = high[q] if value > high[q] else value
        for i in range(3):
            for j in range(3):  # R_hat^T R
                E[i, j] = y[3 + i] * x[3 + j] + y[6 + i] * x[6 + j] + y[9 + i] * x[9 + j]
        log3(E, w)
        est[n, 1] = math.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
        for c, at in ((0, 0), (2, 12), (3, 15)):
            d0, d1, d2 = x[at] - y[at], x[at + 1] - y[at + 1], x[at + 2] - y[at + 2]
            est[n, c] = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        est[n, 4], est[n, 5] = position_attitude_deviations(P, n)


# --------------------------------------------------------------------------- one vehicle's fused step
# A single env steps a batch of one: there, each call from Python into a kernel (~1-1.5 us of dispatch)
# and the numpy calls around it cost more than the physics. The fused step does one whole
# TrackingCore.step of vehicle 0 in one compiled call, by calling the very kernels the batched path
# calls, in its order, on the same arrays: its results are the batched path's bit for bit.


def _step_one(action, scale, attitude_only, force, torque, control, X, current, P, method_args, n_sub, steps,
              control_dt, episode_duration, truncate_at, ref_data, ref, horizons, preview_offsets, offsets, obs, err,
              weights, scales, effort_weight):  # fmt: skip
    """The fused step's code (see :func:`fused_step`, which binds ``_advance`` and ``_evaluate``)."""
    # check_actions' float64 (1, dim) array (float32 to float64 is exact), then the inputs
    a = np.empty((1, action.shape[0]))
    for j in range(action.shape[0]):
        a[0, j] = action[j]
    if not _actions_to_inputs(a, scale, attitude_only, force, torque):
        return 1, 0.0, 0, False, 0.0
    # Simulator.step's kernel call (its t is advanced by the caller)
    if not _advance(X, force, torque, current, P, *method_args, n_sub, 1):
        return 2, 0.0, 0, False, 0.0
    steps[0] += 1
    # observe(): the reference at t, the phase, the observation and error norms, the preview
    t = np.empty(1)
    t[0] = steps[0] * control_dt
    _evaluate(t, ref_data, ref)
    phase = np.empty(1)
    phase[0] = min(t[0] / episode_duration[0], 1.0)
    _observe(X, ref, phase, offsets, obs, err)
    if horizons.shape[0] > 0:
        ahead, rows = np.empty(1), np.empty((1, REF_SIZE))
        for k in range(horizons.shape[0]):
            ahead[0] = t[0] + horizons[k]
            _evaluate(ahead, ref_data, rows)
            _preview(X, rows, preview_offsets[k], PREVIEW_POSITION_BOUND, obs)
    # the reward, the termination and the info's control
    reward, reason = np.empty(1), np.empty(1, dtype=np.int64)
    reward_module.rewards(err, a, weights, scales, effort_weight, reward)
    _terminations(X, err, reason)
    for j in range(3):
        control[j] = force[0, j]
        control[3 + j] = torque[0, j]
    return 0, reward[0], reason[0], steps[0] >= truncate_at[0], t[0]


_advance = _evaluate = None  # bound, in each compiled copy of _step_one, by fused_step


@functools.cache
def fused_step(advance, evaluate):
    """The compiled step of one vehicle, for the physics kernel ``advance`` (see
    :meth:`~auv_gym.Simulator.kernel_parts`) and the reference's ``evaluate(t, data, out)`` (see
    :meth:`~auv_gym.references.Reference.kernel`), compiled on first use.

    ``step(action, ...)`` does what :meth:`TrackingCore.step` does for N = 1 in the nominal world with
    direct actions: the action (dim,) to force and torque (:func:`_actions_to_inputs`), ``n_sub``
    physics steps, the step counter, the reference, observation and error norms (:meth:`TrackingCore.observe`,
    preview included), the reward and the termination code, and the applied ``control`` (6,) of the
    info. It returns (status, reward, reason code, truncated, t): status 0, or 1 (an action is not
    finite) or 2 (the physics refused its input), both with nothing changed but force and torque as
    the batched path leaves them.

    Each copy is :func:`_step_one`'s code with ``advance`` and ``evaluate`` as its globals and a name of
    its own: numba caches it under that name (a closure over dispatchers could not be cached: its key
    would differ in every process).
    """
    scope = dict(globals(), _advance=advance, _evaluate=evaluate)
    step = types.FunctionType(_step_one.__code__, scope, _step_one.__name__)
    step.__qualname__ = f"fused_step_{advance.py_func.__qualname__}_{evaluate.py_func.__qualname__}"
    return njit(cache=True, error_model="numpy")(step)


@njit(cache=True, error_model="numpy")
def _reference_batch_kernel(t, data, out):
    """The ``evaluate(t, data, out)`` of a :class:`~auv_gym.trajectories.ReferenceBatch` (see
    :meth:`TrackingCore._reference_kernel`): data = (vehicles, header, segments, coefficients)."""
    _batch_eval(t, data[0], data[1], data[2], data[3], out)


INFO_KEYS = ("t", "position_error", "attitude_error", "velocity_error", "angular_velocity_error", "control")
"""The keys of every env's ``info`` (s, m, rad, m/s, rad/s, the applied (6,) force and torque in N / Nm)."""

ACTION_MODES = ("direct", "residual", "certified", "thrusters", "residual-thrusters")
"""The ``action_mode`` option's values (see :data:`auv_gym.envs.options.ENV_OPTIONS`)."""

THRUSTER_INFO_KEYS = ("thrust", "saturated")
"""The keys thruster mode adds to the info: each thruster's delivered thrust (N) and whether it saturated."""


def thruster_world(disturbances, thruster_mode: bool):
    """The world a core flies in: in thruster mode the thrusters' own lag and limits replace the
    ``Actuators`` part (a wrench-level lag and saturation), which is dropped; the ``thruster_failure``
    part needs thruster mode."""
    if disturbances is None:
        return None
    if thruster_mode and disturbances.actuators is not None:
        from dataclasses import replace

        disturbances = replace(disturbances, actuators=None)
        return disturbances if disturbances.active else None
    if not thruster_mode and disturbances.thruster_failure is not None:
        raise ValueError("disturbances: the thruster_failure part needs action_mode='thrusters' (a wrench "
                         "action has no thrusters to fail)")  # fmt: skip
    return disturbances


ESTIMATION_INFO_KEYS = ("position_estimation_error", "attitude_estimation_error", "velocity_estimation_error",
                        "angular_velocity_estimation_error", "position_estimation_sd",
                        "attitude_estimation_sd")  # fmt: skip
"""The info's further keys with ``observation="estimated"``: the estimate's errors |b - b_hat| (m), the
angle of R_hat^T R (rad), |nu - nu_hat| (m/s), |Omega - Omega_hat| (rad/s), and the filter's own
standard deviations of the first two, sqrt(trace P_pp) (m) and sqrt(trace P_RR) (rad), the RMS values
of those errors for a consistent filter (:meth:`auv_gym.estimator.Estimator.standard_deviations`)."""


def info_dict(t: float, errors, control: np.ndarray, estimation=None) -> dict:
    """One vehicle's info (:data:`INFO_KEYS`) from its time ``t`` (s), its four error norms (position,
    attitude, velocity, angular velocity, as Python floats) and its applied ``control`` (6,); with
    ``estimation`` (the six figures of :data:`ESTIMATION_INFO_KEYS`) those too."""
    p, a, v, w = errors
    info = {"t": t, "position_error": p, "attitude_error": a, "velocity_error": v, "angular_velocity_error": w,
            "control": control}  # fmt: skip
    if estimation is not None:
        info.update(zip(ESTIMATION_INFO_KEYS, estimation, strict=True))
    return info


RESET_OPTIONS = ("initial_error",)
"""The keys ``reset(options=...)`` accepts."""

RESIDUAL_MODES = ("residual", "certified", "residual-thrusters")
"""The action modes whose action adds to the geometric law (the base law: ``residual_gains``)."""


class TrackingCore:
    """N vehicles tracking one mission's reference, advanced together.

    Every argument after ``mission`` is keyword-only.

    Args:
        mission (Mission | str): a :class:`~auv_gym.missions.Mission` or its name.
        num_envs (int): N, an integer >= 1.
        max_episode_steps (int | None): truncate each episode after this many control steps (the native vector env
            and the SB3 VecEnv, which have no TimeLimit wrapper); None (the single env): never truncate,
            Gymnasium's TimeLimit does.
        references (auv_gym.trajectories.ReferenceBatch | None): per-vehicle references, redrawn at
            each reset (``mission`` is then ignored: each vehicle tracks its own; see
            :mod:`auv_gym.envs.track`). Each episode lasts its reference's duration: the phase is
            ``t / duration`` of that reference and the core truncates it at the first control step at or
            after its end (or at ``max_episode_steps``, whichever comes first).
        preview (tuple): future horizons (s) of a reference preview in the observation (see
            :func:`preview_fields`), default none.
        **options (object): the env options (:mod:`auv_gym.envs.options`, listed below), checked here.
    """

    def __init__(self, mission, *, num_envs=1, max_episode_steps=None, references=None, preview=(), **options):
        self.options = env_options(options, "TrackingCore")
        """Every env option's value (:data:`auv_gym.envs.options.ENV_OPTIONS`), defaults filled in."""
        o = self.options
        control_dt, sim_dt, integrator, duration = o["control_dt"], o["sim_dt"], o["integrator"], o["duration"]
        action_mode, residual_scale, residual_gains = o["action_mode"], o["residual_scale"], o["residual_gains"]
        disturbances, severity = o["disturbances"], o["severity"]
        self.vehicle = get_vehicle(o["vehicle"])
        """The :class:`~auv_gym.vehicles.Vehicle` flown (the ``vehicle`` option)."""
        self.references = references
        if references is not None:
            if references.num_envs != num_envs:
                raise ValueError(f"references holds {references.num_envs} vehicles, not num_envs={num_envs}")
            mission = references.missions[0]
        self.mission: Mission = fly(get_mission(mission), self.vehicle)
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
        self.action_mode = choice(action_mode, "action_mode", ACTION_MODES)
        limits = self.vehicle.limits()  # ODIN: FORCE_LIMIT and TORQUE_LIMIT
        self.action_scale = limits[3:] if self.attitude_only else limits
        """The per-axis force (N) and torque (N m) bounds a wrench action is scaled by (the vehicle's)."""
        self.thrusters = None
        """In thruster mode, the vehicles' :class:`~auv_gym.envs.actuation.ThrusterState`; else None."""
        if self.action_mode in ("thrusters", "residual-thrusters"):
            self.thrusters = ThrusterState(self.vehicle.thrusters, self.num_envs, self.control_dt, self.attitude_only)
        self.action_dim = self.vehicle.thrusters.n if self.action_mode == "thrusters" else self.action_scale.size
        self.sampler = InitialErrorSampler(self.attitude_only)
        self._global_sampler = None  # reset(options={"initial_error": "global"})'s, made when first asked
        self.steps = np.zeros(self.num_envs, dtype=np.int64)
        self.rngs = [np.random.default_rng() for _ in range(self.num_envs)]
        self.obs = np.zeros((self.num_envs, self.obs_dim), dtype=np.float32)
        self.err = np.zeros((self.num_envs, 4))
        self.residual_scale = positive_number(residual_scale, "residual_scale")
        if self.residual_scale > 2:
            raise ValueError(f"residual_scale must be a number in (0, 2], got {residual_scale!r}")
        self.residual_gains = self._residual_gains(residual_gains) if action_mode in RESIDUAL_MODES else None
        self.force = np.zeros((self.num_envs, 3))
        self.torque = np.zeros((self.num_envs, 3))
        self.severity = nonnegative_number(severity, "severity")
        if disturbances is None and self.severity != 1.0:
            raise ValueError(f"severity={severity!r} scales the disturbances, but disturbances is None; pass e.g. "
                             "disturbances='ocean'")  # fmt: skip
        self.disturbances = resolve_disturbances(scaled(disturbances, self.severity))
        self.disturbances = thruster_world(self.disturbances, self.thrusters is not None)
        self.dist = None
        if self.disturbances is not None:
            self.dist = DisturbanceState(self.disturbances, self.num_envs, self.mission.params, self.action_scale,
                                         self.control_dt, self._offsets[:5], self.obs_low, self.obs_high,
                                         thrusters=self.vehicle.thrusters.n)  # fmt: skip
        self.observation = choice(o["observation"], "observation", ("true", "estimated"))
        self.suite = self.estimator = None
        if self.observation == "estimated":
            self._init_estimation(disturbances)
        self._action_shape = (self.num_envs, self.action_dim)
        self._one_action = (self.action_dim,)
        self._ref = np.empty((self.num_envs, REF_SIZE))
        self.reward = reward_module.SO3_REWARD if self.attitude_only else reward_module.SE3_REWARD
        if o["reward_weights"] is not None:  # the reward's ablation (docs/edition2.md, "The reward, examined")
            self.reward = self.reward.reweighted(o["reward_weights"])
        self._reward_weights, self._reward_scales = self.reward.arrays()
        if references is None:  # drawn references are checked when drawn
            self._check_reference_bounds()
        self.control_row = np.zeros(6)
        """Vehicle 0's applied control (6,) at the latest :meth:`step_one` (a new array each step)."""
        self._fused = self._fused_step()

    def _init_estimation(self, disturbances) -> None:
        """The sensors and the navigation filter of ``observation="estimated"``: the ``sensors`` part of
        ``disturbances``, else every default (docs/sensors.md)."""
        from ..estimator import Estimator
        from ..sensors import Sensors, SensorSuite

        if self.action_mode == "certified":
            raise ValueError('action_mode="certified" certifies the law on the true state; it is not defined with '
                             'observation="estimated" (use "direct" or "residual")')  # fmt: skip
        config = sensors_of(disturbances)
        config = Sensors() if config is None else config
        self.suite = SensorSuite(config, self.num_envs, clock_dt=self.sim_dt)
        """The vehicles' sensors (:class:`auv_gym.sensors.SensorSuite`), with ``observation="estimated"``."""
        self.estimator = Estimator(config, self.num_envs)
        """Their navigation filter (:class:`auv_gym.estimator.Estimator`), with ``observation="estimated"``."""
        self.estimation_err = np.zeros((self.num_envs, len(ESTIMATION_INFO_KEYS)))
        """The estimate's errors (N, 4): |b - b_hat| m, the angle of R_hat^T R rad, |nu - nu_hat| m/s,
        |Omega - Omega_hat| rad/s (the info's ``*_estimation_error``), with ``observation="estimated"``."""
        self._clocks = np.zeros((self.n_sub, self.num_envs))  # each physics step's episode times and true states
        self._states = np.zeros((self.n_sub, self.num_envs, 18))
        self._states_read = self._states.view()  # (read-only, as Simulator.state_array: one compiled signature)
        self._states_read.flags.writeable = False
        self._substeps = np.arange(1, self.n_sub + 1)[:, None]

    @property
    def observed_state(self) -> np.ndarray:
        """The packed states (N, 18) the observation and the residual mode's law are computed from:
        the simulator's true state, or with ``observation="estimated"`` the filter's estimate."""
        return self.sim.state_array if self.estimator is None else self.estimator.state

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        del state["_fused"]  # a copy compiles nothing anew: its fused step is rebuilt on its own arrays
        return state

    def __setstate__(self, state) -> None:
        self.__dict__.update(state)
        self._fused = self._fused_step()

    @property
    def reset_reports(self) -> Sequence[dict]:
        """Each vehicle's disturbance draw at its latest reset (``info["disturbance"]``, see
        :meth:`auv_gym.disturbances.DisturbanceState.report`); {} without disturbances."""
        return self.dist.reports if self.dist is not None else [{} for _ in range(self.num_envs)]

    def _residual_gains(self, residual_gains):
        from ..control import GeometricGains, has_tuned_gains, load_gains

        vehicle = self.options["vehicle"]  # the base law's tuned gains are the vehicle's own
        if residual_gains is None:
            residual_gains = "tuned" if has_tuned_gains(self.mission.gains, vehicle) else "thesis"
        if isinstance(residual_gains, dict):
            return GeometricGains(**residual_gains)
        if isinstance(residual_gains, GeometricGains):
            return residual_gains
        return load_gains(self.mission.gains, residual_gains, vehicle)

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

    def truncate_after(self, steps: int) -> None:
        """Truncate every episode after ``steps`` control steps from now on (before the first reset: a front
        end without a TimeLimit gives its default length once the options are checked)."""
        self.max_episode_steps = positive_int(steps, "max_episode_steps")
        self.truncate_at[:] = self.max_episode_steps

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
        """Start a new episode for vehicle ``index`` (see :meth:`reset_vehicles`)."""
        self.reset_vehicles(np.array([index], dtype=np.int64), initial_error, **episode)

    def reset_vehicles(self, index, initial_error="random", **episode) -> None:
        """Start new episodes for the distinct vehicles ``index`` (indices, or a boolean mask) at once,
        with the given initial errors (``"random"``: each drawn with its vehicle's generator; else see
        :func:`~auv_gym.missions.parse_initial_errors`). Each vehicle's episode is bit for bit the one
        :meth:`reset_one` gives it alone: its draws come from its own generators, in the same order.

        With per-vehicle references, ``episode`` (``split``, ``test_episode``: see
        :meth:`auv_gym.trajectories.ReferenceBatch.reset`) chooses the references, drawn first; without
        them (an autoreset) each vehicle goes on with its split. Raises ``ValueError`` as
        :meth:`~auv_gym.Simulator.reset` does, before any state changes, if a vehicle's start is outside
        the model's range."""
        index = np.asarray(index)
        if index.dtype != np.int64 or index.ndim != 1:
            index = np.flatnonzero(index) if index.dtype == bool else index.astype(np.int64).reshape(-1)
        if index.size == 0:
            return
        if self.references is None and episode:
            raise ValueError(f"unknown reset options {sorted(episode)}; allowed: {list(RESET_OPTIONS)}")
        own = [self.rngs[i] for i in index.tolist()]  # each vehicle's generator
        if len(own) > 1 and len(set(map(id, own))) < len(own):  # vehicles sharing a generator draw in turn
            for i in index:
                self.reset_vehicles(np.array([i]), initial_error, **episode)
            return
        given = None  # the initial errors given (the same for every vehicle), checked before anything changes
        sampler = self._sampler_of(initial_error)
        if sampler is None:
            mission = self.mission if self.references is None else self.references.missions[index[0]]
            given = parse_initial_errors(initial_error, mission)
        rngs = own if self.references is None else self._draw_references(index, episode)
        compiled = given is None and compiled_initial_states() is not None  # (numpy's bits: see the function)
        errors, words = self._initial_errors(own, rngs, given, sampler, as_rows=compiled)
        rows = np.empty((index.size, REF_SIZE))
        self._evaluate_reference(np.zeros(index.size), rows, index)
        if compiled:  # drawn errors (an autoreset): the states in one compiled call, and one check pass
            packed = packed_initial_state(errors, rows, self.attitude_only)
            self.sim.reset_rows(packed, index)
        else:
            state = initial_state(self.mission, errors, unpack(rows))
            self.sim.reset(state["b"], state["R"], state["nu"], state["Omega"], index=index)
            packed = self.sim.state_array[index]
        if self.dist is not None:  # drawn after the initial errors: those match the undisturbed env's
            self.dist.reset_vehicles(index, words[:, :8])
            if self.disturbances.mismatch is not None:  # (the current reaches the physics at each step)
                self.sim.set_param_rows(self.dist.param_rows[index], index=index)
        if self.thrusters is not None:
            self.thrusters.reset(index)
            if self.dist is not None and self.disturbances.thruster_failure is not None:
                self.thrusters.onset[index] = self.dist.failure_onset[index]
                self.thrusters.factor[index] = self.dist.failure_factor[index]
        if self.suite is not None:  # the sensors' streams: after the disturbances' (those match the true-state env's)
            start = self.sim.state_array[index]
            self.suite.reset_vehicles(index, words[:, words.shape[1] - SEED_WORDS :], start, t=0.0)
            self.estimator.reset(index, start, self.suite.initial_errors(index))
        if not self.preview and self.dist is None and self.suite is None:  # counters, control, observation: one call
            _restart_into(index, packed, rows, self.episode_duration, self._offsets, self.obs, self.err, self._ref,
                          self.steps, self.force, self.torque)  # fmt: skip
            return
        self.steps[index] = 0
        self.force[index] = 0.0
        self.torque[index] = 0.0
        self._observe_rows(index, np.zeros(index.size), packed, rows)  # observe(index): the same t, states, references

    def _draw_references(self, index, episode) -> list:
        """Draw the vehicles' next references (per-vehicle references); returns the generators their
        initial errors are drawn with (on the test split the episode brings its own)."""
        rngs = [self.references.reset(i, self.rngs[i], **episode) for i in index]
        duration = np.array([self.references.drawn[i].duration for i in index])
        steps = np.ceil(duration / self.control_dt - 1e-9).astype(np.int64)  # the first step at or after its end
        self.episode_duration[index] = duration
        self.truncate_at[index] = steps if self.max_episode_steps is None else np.minimum(steps, self.max_episode_steps)
        return rngs

    def _sampler_of(self, initial_error) -> InitialErrorSampler | None:
        """The sampler of a drawn ``initial_error``: ``"random"``, the env's own; ``"global"``, Haar-uniform
        attitude errors with the env's other ranges (the almost-global tasks' draw, on any env); None for
        given errors."""
        if not isinstance(initial_error, str) or initial_error not in INITIAL_ERROR_KINDS:
            return None
        if initial_error == "random" or self.sampler.kind == initial_error:
            return self.sampler
        if self._global_sampler is None:
            self._global_sampler = InitialErrorSampler(self.attitude_only, "global", self.sampler.angular_velocity)
        return self._global_sampler

    def _initial_errors(self, own, rngs, given, sampler, as_rows=False) -> tuple[dict | np.ndarray, np.ndarray]:
        """The vehicles' initial errors (batched dict; drawn ones ``as_rows``: (k, 18), see
        :meth:`InitialErrorSampler.draw_rows`): ``given`` (parsed) or drawn with ``rngs``; and the raw
        words of each env's generator (``own``) drawn after the errors that seed its disturbance
        streams (8, with disturbances) then its sensors' (:data:`auv_gym.sensors.SEED_WORDS`, with
        ``observation="estimated"``), (k, 8 + 24), (k, 8), (k, 24) or (k, 0)."""
        k = len(own)
        extra = (8 if self.dist is not None else 0) + (SEED_WORDS if self.suite is not None else 0)
        if given is None:
            same = not extra or all(rng is mine for rng, mine in zip(rngs, own, strict=True))
            draw = sampler.draw_rows if as_rows else sampler.draw
            errors, words = draw(rngs, extra=extra if same else 0)
        else:
            errors = {key: np.broadcast_to(value, (k,) + value.shape) for key, value in given.items()}
            words = np.empty((k, 0), dtype=np.uint64)
        if extra and words.shape[1] == 0:
            words = np.array([rng.bit_generator.random_raw(extra) for rng in own], dtype=np.uint64)
        return errors, words

    # ------------------------------------------------------------------ step

    def check_actions(self, actions) -> np.ndarray:
        """Actions as a float64 (N, dim) array; raises ValueError for a wrong shape or type.
        (Finiteness is checked by :meth:`step`, before anything changes.)"""
        a = actions
        if a.__class__ is not np.ndarray or a.shape != self._action_shape or a.dtype.kind != "f":
            # One vehicle: its (dim,) action, or (1, dim); N vehicles: (N, dim).
            shape, also = (self._one_action, (self._action_shape,)) if self.num_envs == 1 else (self._action_shape, ())
            a = real_array(actions, "action", shape, also=also, finite=False, copy=False).reshape(self._action_shape)
        return a.astype(np.float64, copy=False)

    def step(self, actions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Apply actions (clipped to [-1, 1], scaled to N / Nm) for control_dt, observe.

        Returns (rewards (N,), termination reason codes (N,) (0: running, see REASONS), truncated (N,)).
        Raises ValueError, with nothing changed, for a non-finite or misshapen action.
        """
        a = self.check_actions(actions)
        if self.action_mode in ("residual", "residual-thrusters"):
            if not np.all(np.isfinite(a)):
                raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(actions).tolist()}")
            a = np.clip(self.geometric_actions() + self.residual_scale * np.clip(a, -1.0, 1.0), -1.0, 1.0)
        elif self.action_mode == "certified":  # the residual, projected to keep the law's Lyapunov decrease
            if not np.all(np.isfinite(a)):
                raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(actions).tolist()}")
            from ..certified import certified_actions

            a, self.certificate = certified_actions(self, a)  # (auv_gym.certified: what it holds, and where)
        if self.thrusters is not None:  # one command per thruster (auv_gym.envs.actuation)
            commands = a if self.action_mode == "thrusters" else self._allocated_commands(a)
            if not self.thrusters.apply(commands, self.t.astype(np.float64), self.force, self.torque):
                raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(actions).tolist()}")
        elif not _actions_to_inputs(a, self.action_scale, self.attitude_only, self.force, self.torque):
            raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(actions).tolist()}")
        if self.dist is None:
            self._integrate(self.force, self.torque)
        else:
            self._disturbed_step()
        self.steps += 1
        self.observe()
        rewards = np.empty(self.num_envs)
        reasons = np.empty(self.num_envs, dtype=np.int64)
        reward_module.rewards(self.err, a, self._reward_weights, self._reward_scales, self.reward.effort, rewards)
        _terminations(self.sim.state_array, self.err, reasons)
        return rewards, reasons, self.steps >= self.truncate_at

    def step_one(self, action) -> tuple[float, int, bool, float]:
        """The single env's step (N = 1): :meth:`step` for vehicle 0, as Python scalars (reward,
        termination reason code, truncated, t), the info's control in :attr:`control_row`. In the
        nominal world with direct actions it runs as one compiled call (:func:`fused_step`), bit for
        bit :meth:`step`'s; otherwise it is :meth:`step`. Raises as :meth:`step` does, with nothing
        changed."""
        fused = self._fused
        if fused is None:
            rewards, reasons, truncated = self.step(action)
            self.control_row = np.concatenate([self.force[0], self.torque[0]])
            return float(rewards[0]), int(reasons[0]), bool(truncated[0]), float(self.steps[0] * self.control_dt)
        a = action
        if a.__class__ is not np.ndarray or a.shape != self._one_action or a.dtype not in _FUSED_DTYPES:
            a = self.check_actions(action)[0]  # raises for a wrong shape or type, as step does
        _, X, current, P, method_args = self.sim.kernel_parts()  # (its kernel is in the fused step)
        status, reward, reason, truncated, t = fused[0](a, *fused[1], X, current, P, method_args, *fused[2])
        if status == 1:
            raise ValueError(f"action must be finite (no NaN or inf), got {np.asarray(action).tolist()}")
        if status == 2:  # (not reached: actions are clipped far inside the model's range) Simulator.step names it
            self.sim.step(self.force, self.torque, n_steps=self.n_sub)
        self.sim.t += self.n_sub * self.sim.dt
        self.control_row = self._control.copy()
        return reward, reason, truncated, t

    def _fused_step(self):
        """(kernel, arguments before the simulator's, arguments after them) of :meth:`step_one`'s
        compiled path, or None where it does not apply (see :meth:`step_one`)."""
        kernel = self._reference_kernel()
        if self.num_envs != 1 or self.dist is not None or self.action_mode != "direct" or kernel is None:
            return None
        if self.suite is not None:
            return None
        if self.sim.n_chunks != 1:
            return None
        evaluate, ref_data = kernel
        self._control = np.zeros(6)
        horizons = np.array(self.preview, dtype=np.float64)
        before = (self.action_scale, self.attitude_only, self.force, self.torque, self._control)
        after = (self.n_sub, self.steps, self.control_dt, self.episode_duration, self.truncate_at, ref_data,
                 self._ref, horizons, np.array(self._preview_offsets, dtype=np.int64), self._offsets, self.obs,
                 self.err, self._reward_weights, self._reward_scales, self.reward.effort)  # fmt: skip
        return fused_step(self.sim.kernel_parts()[0], evaluate), before, after

    def _reference_kernel(self):
        """The compiled ``(evaluate, data)`` of vehicle 0's reference (see
        :meth:`~auv_gym.references.Reference.kernel`), or None."""
        if self.references is None:
            return self.mission.reference.kernel()
        batch = self.references
        data = (np.zeros(1, dtype=np.int64), batch.header, batch.segments, batch.coefficients)
        return _reference_batch_kernel, data

    def _disturbed_step(self) -> None:
        """Thruster lag/saturation, external force/torque and current over one control interval, for
        all vehicles at once (auv_gym.disturbances.DisturbanceState)."""
        dist = self.dist
        force, torque = dist.load(self.force, self.torque)  # self.force / torque become the applied control
        if self.disturbances.current is not None:
            self.sim.current = dist.current
        self._integrate(force, torque)
        dist.advance()

    def _allocated_commands(self, a) -> np.ndarray:
        """The thruster commands (N, n) of the normalised wrench actions ``a`` (N, dim) (residual-thrusters
        mode): the wrench a times the action scale through the allocator (pseudo-inverse with scaling,
        :func:`auv_gym.thrusters.allocate`). Non-finite actions pass through (``apply`` refuses them)."""
        if not np.all(np.isfinite(a)):
            return np.full((a.shape[0], self.vehicle.thrusters.n), np.nan)
        wrench = a * self.action_scale
        if self.attitude_only:
            wrench = np.concatenate([np.zeros_like(wrench), wrench], axis=1)
        return allocate(self.vehicle.thrusters, wrench).commands

    def _integrate(self, force, torque) -> None:
        """The physics over one control interval under the body load ``force``, ``torque`` (N, 3); with
        ``observation="estimated"`` the physics' states after each of its steps kept (one kernel call),
        then the sensors sampled and the filter updated at each (they run on the simulation clock,
        docs/sensors.md)."""
        if self.suite is None:
            self.sim.step(force, torque, n_steps=self.n_sub)
            return
        self.sim.step(force, torque, n_steps=self.n_sub, states=self._states)  # the physics, keeping each step's state
        np.multiply(self.steps * self.n_sub + self._substeps, self.sim_dt, out=self._clocks)  # the steps' times
        self.estimator.sense_and_update(self.suite, self._states_read, self._clocks)

    def geometric_actions(self) -> np.ndarray:
        """The geometric law's normalised, saturated output at the observed state (N, dim) (residual mode:
        the true state, or the estimate with ``observation="estimated"``)."""
        from ..control import geometric_control

        X = self.observed_state
        state = unpack_states(X)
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
            if self.suite is not None:
                self._observe_estimate(t, self.sim.state_array, self._ref, self.obs, self.err, self.estimation_err)
                return
            _observe(self.sim.state_array, self._ref, self._phase(t), self._offsets, self.obs, self.err)
            self._observe_preview(t, self.sim.state_array, self.obs)
            if self.dist is not None:
                self.dist.add_sensor_noise(self.obs)
            return
        t = self.steps[index] * self.control_dt
        ref = np.empty((len(index), REF_SIZE))
        self._evaluate_reference(t, ref, index)
        self._observe_rows(index, t, self.sim.state_array[index], ref)

    def _observe_rows(self, index, t, X, ref) -> None:
        """:meth:`observe` of the vehicles ``index`` at their times t (k,), from their states X (k, 18) and
        their references at t, ref (k, 24)."""
        if self.suite is not None:
            obs = np.empty((len(index), self.obs_dim), dtype=np.float32)
            err, est = np.empty((len(index), 4)), np.empty((len(index), len(ESTIMATION_INFO_KEYS)))
            self._observe_estimate(t, X, ref, obs, err, est, index)
            self.obs[index], self.err[index], self._ref[index], self.estimation_err[index] = obs, err, ref, est
            return
        if not self.preview and self.dist is None:  # one compiled call (the autoreset's)
            index = np.asarray(index, dtype=np.int64)
            _observe_into(index, t, X, ref, self.episode_duration, self._offsets, self.obs, self.err, self._ref)
            return
        obs = np.empty((len(index), self.obs_dim), dtype=np.float32)
        err = np.empty((len(index), 4))
        _observe(X, ref, self._phase(t, index), self._offsets, obs, err)
        self._observe_preview(t, X, obs, index)
        if self.dist is not None:
            self.dist.add_sensor_noise(obs, index)
        self.obs[index], self.err[index], self._ref[index] = obs, err, ref

    def _observe_estimate(self, t, X, ref, obs, err, est, index=None) -> None:
        """``observation="estimated"``: the vehicles' (all, or ``index``) observation rows ``obs`` from
        their estimates, the error norms ``err`` from their true states ``X`` (reward, termination,
        info), and the estimate's errors ``est`` (:attr:`estimation_err`), in one compiled call
        (:func:`_observe_estimates`); the preview fields after it, from the estimate (already inside
        their bounds: :func:`_preview` clips them)."""
        P = self.estimator.kernel_parts()[1]
        if index is None:
            X_hat, duration = self.estimator.state, self.episode_duration
        else:
            X_hat, duration, P = self.estimator.state[index], self.episode_duration[index], P[index]
        X = read_only(X)  # the step's states are; a reset's rows are not (one compiled signature for both)
        _observe_estimates(X, X_hat, ref, t, duration, self._offsets, self.obs_low, self.obs_high, P, obs, err, est)
        self._observe_preview(t, X_hat, obs, index)

    # ------------------------------------------------------------------ views

    def state(self, index: int) -> dict:
        """Vehicle ``index``'s state: b (3,), R (3, 3), nu (3,), Omega (3,) (copies)."""
        x = self.sim.state_array[index]
        return {name: value.copy() for name, value in unpack_states(x).items()}

    def info_columns(self) -> dict:
        """The one construction of the envs' info: each of :data:`INFO_KEYS` as an array over vehicles
        (t (N,), the four error norms (N,), control (N, 6)), and with ``observation="estimated"`` each
        of :data:`ESTIMATION_INFO_KEYS` (N,); the front ends slice it."""
        columns = {"t": self.t.astype(np.float64)}
        for k, key in enumerate(INFO_KEYS[1:5]):
            columns[key] = self.err[:, k].copy()
        columns["control"] = self.control
        if self.thrusters is not None:
            columns["thrust"] = self.thrusters.delivered.copy()
            columns["saturated"] = self.thrusters.saturated.copy()
        if self.estimator is not None:
            for k, key in enumerate(ESTIMATION_INFO_KEYS):
                columns[key] = self.estimation_err[:, k].copy()
        return columns

    def infos(self) -> list[dict]:
        """:meth:`info_columns` split into one dict per vehicle."""
        return self.info_rows(np.arange(self.num_envs))

    def info_rows(self, index) -> list[dict]:
        """The infos (see :data:`INFO_KEYS`) of the vehicles ``index``, one dict each, built from their
        rows only (each float a Python float, ``control`` a (6,) array)."""
        index = np.asarray(index, dtype=np.int64)
        t = (self.steps[index] * self.control_dt).astype(np.float64).tolist()
        control = np.concatenate([self.force[index], self.torque[index]], axis=1)
        if self.estimator is not None:
            rows = zip(t, self.err[index].tolist(), control, self.estimation_err[index].tolist(), strict=True)
            rows = [info_dict(*row) for row in rows]
        else:
            rows = [info_dict(*row) for row in zip(t, self.err[index].tolist(), control, strict=True)]
        if self.thrusters is not None:
            for row, i in zip(rows, index.tolist(), strict=True):
                row.update(self.thruster_info(i))
        return rows

    def info(self, index: int) -> dict:
        """Vehicle ``index``'s info (see :data:`INFO_KEYS`): :meth:`info_rows`' for one vehicle (the single
        env's, every step)."""
        control = np.concatenate([self.force[index], self.torque[index]])
        t = float(self.steps[index] * self.control_dt)
        info = info_dict(t, self.err[index].tolist(), control, self.estimation_info(index))
        if self.thrusters is not None:
            info.update(self.thruster_info(index))
        return info

    def thruster_info(self, index: int) -> dict:
        """Vehicle ``index``'s thruster keys of the info (thruster mode; else {}): ``thrust`` (n,), what
        each thruster delivered over the latest step (N), and ``saturated`` (n,) bool, whether its command
        asked for at least its limit."""
        if self.thrusters is None:
            return {}
        return {"thrust": self.thrusters.delivered[index].copy(), "saturated": self.thrusters.saturated[index].copy()}

    def estimation_info(self, index: int):
        """Vehicle ``index``'s estimate errors (the six figures of :data:`ESTIMATION_INFO_KEYS`, Python
        floats), or None with ``observation="true"``."""
        return None if self.estimator is None else self.estimation_err[index].tolist()


TrackingCore.__doc__ += f"""
    The env options (every front end takes them, with these defaults):

{options_doc(indent="    ")}
"""
