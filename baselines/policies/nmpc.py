"""Nonlinear model predictive control (NMPC) on SE(3), solved with CasADi: real-time iteration (``sqpmethod``
with OSQP) by default, IPOPT for cold starts and as an option.

At every control step the controller solves, for each vehicle, the optimal control problem

    min_{u_0..u_{N-1}}  sum_{k=1..N} c_k l(e_k) + sum_{k=0..N-1} c_k w_u mean(u_k^2) + c_T l(e_N)
    s.t.  s_0 = the measured state,  s_{k+1} = F_k(s_k, u_k),  -1 <= u_k <= 1   (hard: the env's action box)

and applies u_0 (the receding horizon; docs/nmpc.md states every choice):

- **Model.** The prediction model is the nominal still-water plant of docs/model.md (Section 3.1, or 3.2
  on the attitude mission), built from the policy's :class:`~auv_gym.params.VehicleParams` (the
  mission's ODIN by default), never retyped. The state s = (b, R, nu, Omega) (18 numbers; R's nine
  entries) or (R, Omega) on the attitude-only plant; the controls u are the normalised actions, so the
  force is ``u * limit``. F_k is classical RK4 (``substeps`` steps per interval, 3 by default: the
  rotational drag's rate 13.6 |Omega| /s makes one RK4 step per 0.25 s unstable above 0.82 rad/s) with u
  held, as the env holds it. The grid is uniform, N intervals of ``step`` (coarser than ``control_dt``, so that a few
  nodes span a long horizon); u_0 is applied for one ``control_dt`` and the problem solved again. (A first
  interval of ``control_dt`` was tried: the solver then postponed every correction to the next, longer
  interval, and a heave episode ended with a 0.3 rad yaw error held; docs/nmpc.md.) RK4 on R's entries
  leaves SO(3) by O(h^5) per step; over a horizon that is below 1e-6 and only affects predictions, never
  the plant. The quadratic drag D |nu| nu is smoothed to D sqrt(nu^2 + eps^2) nu, eps = 1e-3 m/s (or
  rad/s), which changes the force by at most |D| eps^2 / 2 < 2e-4 N and makes the problem twice
  differentiable.
- **Attitude error without singularity.** The attitude error is ``||R - R_r||_F^2 / 2 = 3 - tr(Q) =
  (2 sin(theta / 2))^2`` on SO(3), Q = R_r^T R: a polynomial in R's entries, smooth everywhere (and, unlike
  3 - tr(Q), never negative off SO(3), where the solvers' iterates may stray), minimal only at Q = I, and
  equal to theta^2 (the reward's |log Q|, squared) to fourth order. No Euler angles or quaternion sign
  ambiguity enter the problem.
- **Cost aligned with the env's reward** r = 1 - sum_j w_j tanh(e_j / s_j) - w_u mean(a^2)
  (:mod:`auv_gym.envs.reward`): the same error norms e_j (|x|, the attitude error above, |v|, |omega|,
  the tracking errors of docs/model.md Section 4), weights w_j and scales s_j, and the same effort term.
  tanh(z) is replaced by the pseudo-Huber rho(z) = delta (sqrt(1 + (z / delta)^2) - 1): z - delta in
  the tracking regime where tanh(z) ~ z, quadratic below delta (smooth at zero), and without tanh's
  saturation, which would leave large errors with no gradient. Each interval's cost is multiplied by
  c_k = (its length) / control_dt, so the objective approximates minus the return over the horizon
  (plus a constant); c_T = ``terminal_weight`` (in control steps) prices the tail beyond it.
- **Solver.** By default the real-time iteration (``solver="rti"``): one full SQP step per control step
  (CasADi's ``sqpmethod``, no line search), its QP solved by OSQP, with the reweighted Gauss-Newton Hessian
  2 c rho'(|r|^2) J^T J of each residual block (the Hessian of the quadratic majorising rho, which is concave
  in |r|^2; convex QPs, no second derivatives of the dynamics). Cold starts are solved to convergence by
  IPOPT, whose solution the RTI then tracks; ``solver="ipopt"`` uses IPOPT at every step (docs/nmpc.md
  measures both).
- **Warm start** from the previous solution shifted by one control step (interpolated on the grid),
  carried in ``predict``'s recurrent ``state``; at an episode's start (``episode_start`` or no state) from
  the measured state held at every node, with the fallback law's action (``cold_guess="hold"``; or that
  action rolled out in the prediction model, ``"rollout"``, the first default). The predicted
  states are boxed loosely (R's entries 1.5, nu 5 m/s, Omega 10 rad/s), far outside what the env allows,
  so that the solvers' trial points keep RK4 finite.
- **Fallback.** A solve that fails (its solver's status not a success) or is late falls back, for that step
  and vehicle, to the geometric law (the tuned gains where they ship, else the thesis'): the action is
  the law's, the flag is set in :attr:`NMPCController.last_info` and counted per episode by the
  evaluation (``nmpc_fallbacks``). "Late" is by default ``max_iter`` IPOPT iterations (deterministic:
  same seed, same actions on any load); ``max_wall_time`` adds a wall-clock deadline for real-time use,
  whose fallbacks then depend on the machine.
- **The reference** over the horizon is the mission's own (:attr:`Mission.reference`, the reference the
  env is built from), at t + s_k with t = phase * duration from the observation's ``phase`` field, held
  after the duration as the env holds it. AUVTrack-v0 draws a reference per episode, known to the
  policy only through its observation: there the horizon's reference is built from the observation's
  preview, interpolated between its horizons (:meth:`NMPCController.preview_reference_rows`); an
  AUVTrack-v0 env without a preview is refused (``ValueError`` naming ``preview_horizons``).
- **Thruster mode** (``for_env(env, thrusters=True)``, the spec ``nmpc-thrusters``): the decision variables
  are the thrusters' target thrusts within their limits (hard constraints), the wrench their allocation
  matrix's product through the thrusters' first-order lag (n more states, exact per substep); the actions
  are the commands of the inverse thrust curve, and the fallback the geometric law through the allocator
  (:class:`PredictionModel`, docs/nmpc.md).
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from auv_gym import so3
from auv_gym.control import GeometricGains, geometric_control_from_errors, has_tuned_gains, load_gains
from auv_gym.envs.reward import SE3_REWARD, SO3_REWARD
from auv_gym.missions import state_from_errors
from auv_gym.thrusters import ThrusterSet, advance_thrust, allocate, command_for_thrust, steady_thrust
from auv_gym.validation import nonnegative_number, positive_int, positive_number

from .base import ObservationPolicy, env_core

DRAG_SMOOTHING = 1e-3
"""eps (m/s, rad/s) of the smoothed drag D sqrt(nu^2 + eps^2) nu of the prediction model (see the module docstring)."""

SUCCESS_STATUSES = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
"""IPOPT's return statuses whose solution is applied; any other falls back."""

RTI_SUCCESS_STATUSES = ("Solve_Succeeded", "Maximum_Iterations_Exceeded", "Search_Direction_Becomes_Too_Small")
"""sqpmethod's return statuses whose iterate the RTI applies: converged, the planned ``sqp_iterations`` done
(RTI's normal end), or a step below its minimum size (at a solution). Any other (a QP that failed) falls back."""


HESSIAN_REGULARISATION = 1e-6
"""Added to the Gauss-Newton Hessian's diagonal, so that the QP is strictly convex (node 0's state, fixed by
its equality constraint, has no cost of its own)."""

SOLVERS = ("rti", "ipopt")
"""The NMPC's solvers (:attr:`NMPCSettings.solver`)."""

HESSIANS = ("reweighted", "gauss-newton", "exact")
"""The Hessians of the RTI's QPs (:attr:`NMPCSettings.hessian`)."""

COLD_GUESSES = ("rollout", "hold")
"""The cold start's initial guesses (:attr:`NMPCSettings.cold_guess`)."""

QP_SOLVERS = ("osqp", "qrqp", "qpoases")
"""The RTI's QP solvers (:attr:`NMPCSettings.qp_solver`), CasADi ``conic`` plugins in its PyPI wheel."""


@dataclass(frozen=True)
class NMPCSettings:
    """The NMPC's horizon, grid, cost shape and solver limits.

    Attributes:
        horizon: N, the number of control intervals predicted (>= 1).
        step: the length (s) of every interval.
        substeps: RK4 steps per interval (>= 1); 3 keeps RK4 stable on the rotational drag up to 2.46 rad/s.
        terminal_weight: c_T, the terminal error cost in control steps' worth of stage cost (>= 0).
        effort_scale: multiplies the reward's effort weight w_u (> 0).
        huber_delta: delta of the pseudo-Huber rho (> 0): the normalised error below which the cost is
            quadratic.
        max_iter: IPOPT's iteration limit (cold starts, and every step with ``solver="ipopt"``); a solve that
            reaches it is late and falls back (>= 1).
        max_wall_time: an optional wall-clock deadline (s) per solve; a solve over it falls back
            (None: no deadline, so the actions never depend on the machine's speed).
        tol: the convergence tolerance (IPOPT's ``tol``; the RTI's primal and dual residual tolerances).
        jit: compile the problem's functions with the system C compiler (CasADi's JIT; IPOPT only).
        mu_init, acceptable_tol: IPOPT's initial barrier parameter and "acceptable" tolerance.
        solver: ``"rti"`` (the default: real-time iteration, CasADi's ``sqpmethod``, ``sqp_iterations`` SQP
            steps per control step from the shifted warm start, IPOPT at cold starts) or ``"ipopt"`` (every
            step solved to convergence).
        sqp_iterations: SQP iterations per control step for ``"rti"`` when warm (>= 1; 1 is RTI proper).
        hessian: the RTI's QP Hessian (IPOPT always uses the exact one): ``"reweighted"`` (the default: the
            cost's reweighted Gauss-Newton Hessian, positive semidefinite, no second derivatives of the
            dynamics), ``"gauss-newton"`` (the generalised Gauss-Newton Hessian; its full steps go bang-bang,
            docs/nmpc.md) or ``"exact"`` (the Lagrangian's, regularised to convexity).
        qp_solver: the RTI's QP solver, a CasADi ``conic`` plugin: ``"osqp"`` (the default), ``"qrqp"`` or
            ``"qpoases"`` (both measured slower or failing on this problem, docs/nmpc.md).
        cold_guess: the cold start's guess for the nodes: ``"hold"`` (the default: every node at the measured
            state, the controls at the fallback law's action; multiple shooting accepts the infeasible guess) or
            ``"rollout"`` (the first published default: that action held and rolled out in the model). On the
            drag-free attitude plant the rollout spins up, and IPOPT converged to a plan with an extra
            revolution; the held guess is as good or better on all eight mission/world pairs (docs/nmpc.md).
    """

    horizon: int = 8
    step: float = 0.25
    substeps: int = 3
    terminal_weight: float = 20.0
    effort_scale: float = 1.0
    huber_delta: float = 0.1
    max_iter: int = 100
    max_wall_time: float | None = None
    tol: float = 1e-4
    jit: bool = False
    mu_init: float = 1e-3
    acceptable_tol: float = 1e-3
    solver: str = "rti"
    sqp_iterations: int = 1
    hessian: str = "reweighted"
    qp_solver: str = "osqp"
    cold_guess: str = "hold"

    def __post_init__(self):
        positive_int(self.horizon, "horizon")
        positive_number(self.step, "step", "s")
        positive_int(self.substeps, "substeps")
        nonnegative_number(self.terminal_weight, "terminal_weight")
        positive_number(self.effort_scale, "effort_scale")
        positive_number(self.huber_delta, "huber_delta")
        positive_int(self.max_iter, "max_iter")
        if self.max_wall_time is not None:
            positive_number(self.max_wall_time, "max_wall_time", "s")
        positive_number(self.tol, "tol")
        positive_int(self.sqp_iterations, "sqp_iterations")
        checks = (("solver", SOLVERS), ("hessian", HESSIANS), ("qp_solver", QP_SOLVERS), ("cold_guess", COLD_GUESSES))
        for name, allowed in checks:
            if getattr(self, name) not in allowed:
                raise ValueError(f"{name} must be one of {allowed}, got {getattr(self, name)!r}")
        if self.jit and self.solver != "ipopt":
            raise ValueError("jit: CasADi's JIT is wired for solver='ipopt' only")

    def to_dict(self) -> dict:
        """Plain form (for JSON); ``NMPCSettings(**d)`` rebuilds it."""
        return asdict(self)


TUNED_SETTINGS_FILE = Path(__file__).with_name("nmpc_tuned.json")
"""The shipped tuning results of the NMPC's settings, per mission (ODIN, nominal world): written by
``auv-gym tune --controllers nmpc --method optuna --out baselines/policies/nmpc_tuned.json``
(:func:`baselines.harness.tuning.tune_nmpc_all`), read by the ``nmpc-tuned`` spec (docs/nmpc.md)."""


def tuned_settings(mission, vehicle: str = "odin", path: Path = TUNED_SETTINGS_FILE) -> NMPCSettings:
    """The tuned :class:`NMPCSettings` of ``mission`` (a :class:`~auv_gym.missions.Mission` or its name) from
    ``path``. ``ValueError`` naming the mission where none ships (the settings were tuned for ODIN only)."""
    name = getattr(mission, "name", mission)
    table = json.loads(Path(path).read_text()) if Path(path).exists() else {}
    entry = table.get("nmpc", {}).get(name) if vehicle == "odin" else None
    if entry is None:
        raise ValueError(f"no tuned NMPC settings for mission {name!r} (vehicle {vehicle!r}) in {path}; tune them "
                         "with auv-gym tune --controllers nmpc --method optuna")  # fmt: skip
    return NMPCSettings(**entry["settings"])


def _import_casadi():
    try:
        import casadi
    except ImportError:  # pragma: no cover - depends on the installation
        raise ImportError("the nmpc controller needs CasADi: pip install 'auv-gym[nmpc]'") from None
    return casadi


def _cross(ca, a, b):
    return ca.vertcat(a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _hat(ca, w):
    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))


def _smooth_abs(ca, z):
    return ca.sqrt(z * z + DRAG_SMOOTHING**2)


class PredictionModel:
    """The nominal plant of docs/model.md (3.1, or 3.2 when ``attitude_only``) as CasADi expressions.

    State layout (the packed state's, docs/model.md Section 1): SE(3) ``(b, R row-major, nu, Omega)``
    (18); attitude-only ``(R row-major, Omega)`` (12). Controls: the normalised actions (6 or 3) times
    ``action_scale``.

    With ``thrusters`` (a :class:`~auv_gym.thrusters.ThrusterSet`: thruster mode) the controls are the n
    thrusters' steady target thrusts normalised by their forward limits, v_i = T_i / max_forward_i, bounded by
    [-max_reverse_i, max_forward_i] / max_forward_i (:attr:`control_bounds`), and the state gains the n lagged
    thrusts z_i (same normalisation) after the body's: the wrench is B (max_forward * z) through the first-order
    lag, advanced exactly over each RK4 substep with v held, its mean over the substep held in the RK4 as the
    env holds the mean over a control step (:meth:`step_function`).
    """

    def __init__(self, params, action_scale, attitude_only: bool, thrusters=None):
        self.params = params
        self.attitude_only = attitude_only
        self.action_scale = np.asarray(action_scale, dtype=np.float64)
        self.nx = self.body_nx = 12 if attitude_only else 18
        self.nu = 3 if attitude_only else 6
        self.thrusters = thrusters
        if thrusters is not None:
            lower, upper = thrusters.limits
            self.thrust_scale = upper.copy()
            """max_forward (n,): the thrust (N) of a normalised control or lag state of 1."""
            self.nx, self.nu = self.body_nx + thrusters.n, thrusters.n

    @property
    def control_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) (nu,) of the controls: the action box, or the thrust limits normalised."""
        if self.thrusters is None:
            return -np.ones(self.nu), np.ones(self.nu)
        lower, upper = self.thrusters.limits
        return lower / self.thrust_scale, upper / self.thrust_scale

    def split(self, s):
        """(b, R, nu, Omega) of a state vector (b and nu zero on the attitude-only plant)."""
        ca = _import_casadi()
        if self.attitude_only:
            return ca.DM.zeros(3), ca.reshape(s[0:9], 3, 3).T, ca.DM.zeros(3), s[9:12]
        return s[0:3], ca.reshape(s[3:12], 3, 3).T, s[12:15], s[15:18]

    def rates(self, s, u):
        """ds/dt at state ``s`` under normalised controls ``u`` (wrench mode)."""
        ca = _import_casadi()
        return self.body_rates(s, u * ca.DM(self.action_scale))

    def body_rates(self, s, wrench):
        """d(body state)/dt at the body state ``s`` under the body ``wrench`` (force and torque (6), or the
        torque (3) on the attitude-only plant)."""
        ca = _import_casadi()
        p = self.params
        M, J = ca.DM(p.M), ca.DM(p.J)
        M_inv, J_inv = ca.DM(np.linalg.inv(p.M)), ca.DM(np.linalg.inv(p.J))
        b, R, nu, Om = self.split(s)
        g = R.T @ ca.DM([0.0, 0.0, 1.0])  # R^T e3
        dR = R @ _hat(ca, Om)
        dR_flat = ca.reshape(dR.T, 9, 1)
        tau = wrench[-3:]
        restoring = -_cross(ca, ca.DM(p.r_cb_vector), p.buoyancy * g)
        if self.attitude_only:
            dOm = J_inv @ (_cross(ca, J @ Om, Om) + restoring + tau)
            return ca.vertcat(dR_flat, dOm)
        phi = wrench[0:3]
        drag_nu = ca.DM(p.D_nu) * _smooth_abs(ca, nu) * nu
        drag_Om = ca.DM(p.D_Omega) * _smooth_abs(ca, Om) * Om
        if np.any(p.L_nu != 0) or np.any(p.L_Omega != 0):  # linear drag (the BlueROV2's); none on ODIN,
            drag_nu = drag_nu + ca.DM(p.L_nu) * nu  # whose expressions stay as they were, bit for bit
            drag_Om = drag_Om + ca.DM(p.L_Omega) * Om
        Mnu = M @ nu
        dnu = M_inv @ (_cross(ca, Mnu, Om) + drag_nu + (p.weight - p.buoyancy) * g + phi)
        dOm = J_inv @ (_cross(ca, J @ Om, Om) + _cross(ca, Mnu, nu) + drag_Om + restoring + tau)
        return ca.vertcat(R @ nu, dR_flat, dnu, dOm)

    def step_function(self, h: float, substeps: int):
        """The CasADi Function F(s, u) -> s after ``h`` seconds of RK4 (``substeps`` steps), u held."""
        ca = _import_casadi()
        s = ca.SX.sym("s", self.nx)
        u = ca.SX.sym("u", self.nu)
        dt = h / substeps
        if self.thrusters is not None:
            return ca.Function("F", [s, u], [self._thruster_steps(ca, s, u, dt, substeps)])
        y = s
        for _ in range(substeps):
            k1 = self.rates(y, u)
            k2 = self.rates(y + dt / 2 * k1, u)
            k3 = self.rates(y + dt / 2 * k2, u)
            k4 = self.rates(y + dt * k3, u)
            y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        return ca.Function("F", [s, u], [y])

    def _thruster_steps(self, ca, s, v, dt: float, substeps: int):
        """Thruster mode: per substep, the lag's mean thrust over it (exact for v held, as the env's
        :func:`~auv_gym.thrusters.mean_thrust`) gives the wrench held in one RK4 step of the body, then the lag
        state advances exactly (:func:`~auv_gym.thrusters.advance_thrust`). Exact in the lag at any time
        constant (the T200's 0.03 s is below the substep, where an RK4 step of the lag would be unstable)."""
        factors = ca.DM(self.thrusters.lag_factors(dt))
        mean_factors = ca.DM(self.thrusters.mean_lag_factors(dt))
        allocation = ca.DM(self.thrusters.B * self.thrust_scale)  # (6, n): wrench of normalised thrusts
        y, z = s[: self.body_nx], s[self.body_nx :]
        for _ in range(substeps):
            wrench = allocation @ (v + (z - v) * mean_factors)
            if self.attitude_only:
                wrench = wrench[3:6]
            k1 = self.body_rates(y, wrench)
            k2 = self.body_rates(y + dt / 2 * k1, wrench)
            k3 = self.body_rates(y + dt / 2 * k2, wrench)
            k4 = self.body_rates(y + dt * k3, wrench)
            y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            z = v + (z - v) * factors
        return ca.vertcat(y, z)

    def pack(self, state: dict) -> np.ndarray:
        """Packed state vectors (n, nx) from a batched state dict b, R, nu, Omega."""
        R = state["R"].reshape(-1, 9)
        if self.attitude_only:
            return np.concatenate([R, state["Omega"]], axis=1)
        return np.concatenate([state["b"], R, state["nu"], state["Omega"]], axis=1)

    def unpack(self, s: np.ndarray) -> dict:
        """A batched state dict from packed state vectors (n, nx)."""
        s = np.atleast_2d(s)
        zeros = np.zeros((s.shape[0], 3))
        if self.attitude_only:
            return {"b": zeros, "R": s[:, 0:9].reshape(-1, 3, 3), "nu": zeros, "Omega": s[:, 9:12]}
        return {"b": s[:, 0:3], "R": s[:, 3:12].reshape(-1, 3, 3), "nu": s[:, 12:15], "Omega": s[:, 15:18]}


STATE_BOX = {
    False: np.array([np.inf] * 3 + [1.5] * 9 + [5.0] * 3 + [10.0] * 3),
    True: np.array([1.5] * 9 + [10.0] * 3),
}
"""|s_i| bounds on the predicted states (b free; R's entries 1.5; nu 5 m/s; Omega 10 rad/s), by plant."""

LAG_STATE_BOX = 2.0
"""|z_i| bound on the predicted lagged thrusts (normalised; they stay within the control bounds, |v| <= 1)."""

REF_PARAMS = 18
"""Reference entries per node in the problem's parameter vector: b_r, R_r (row-major), nu_r, Omega_r."""


def _frame_from_gravity(g: np.ndarray) -> np.ndarray:
    """A rotation R (3, 3) with R^T e3 = g / |g| (its third row), the yaw fixed by keeping e1 (or e2, when g is
    near e1) in the first row's plane."""
    r3 = np.asarray(g, dtype=np.float64) / np.linalg.norm(g)
    a = np.array([1.0, 0.0, 0.0]) if abs(r3[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    r1 = a - (a @ r3) * r3
    r1 /= np.linalg.norm(r1)
    return np.stack([r1, np.cross(r3, r1), r3])


def _pseudo_huber(ca, z2, delta):
    """rho(z) = delta (sqrt(1 + z^2 / delta^2) - 1), from z^2."""
    return delta * (ca.sqrt(1 + z2 / delta**2) - 1)


class NMPCController(ObservationPolicy):
    """Receding-horizon NMPC (see the module docstring), with SB3's ``predict``.

    Args:
        mission (Mission | str): mission (or name): its nominal model, reference and reward.
        settings (NMPCSettings | None): horizon, grid, cost and solver limits (default: ``NMPCSettings()``).
        action_scale (array_like | None): actuator limits per action component (default: the env's);
            the hard bounds of the problem.
        params (VehicleParams | None): the nominal model predicted (default: the mission's).
        control_dt (float): the env's control interval (s): how long u_0 acts before the next solve, and the
            warm start's shift.
        duration (float | None): the env's mission duration (s), which the observation's phase is a fraction of
            and after which the reference holds (default: the mission's).
        fallback_gains (GeometricGains | None): gains of the fallback geometric law (default: the tuned
            gains of the mission's gain set where they ship, else the thesis').
        thrusters (ThrusterSet | None): thruster mode: the vehicle's :class:`~auv_gym.thrusters.ThrusterSet`,
            whose thrusts are the decision variables, bounded by their limits, through the lag (see
            :class:`PredictionModel`); the actions are then the thruster commands (n,), float64, and the
            fallback is the geometric law through the allocator (as ``geometric+alloc``). None: wrench mode.
        preview (tuple): the preview horizons (s) of the observation (AUVTrack-v0's ``preview_horizons``): the
            reference over the horizon is then built from the observation (:meth:`preview_reference_rows`), not
            from the mission. Empty: the mission's reference.

    ``predict``'s ``state`` is an (n, 1 + nw) array per vehicle: a validity flag and the previous
    solution (pass back what it returns). After each call :attr:`last_info` holds, per vehicle of the
    batch, ``nmpc_fallback`` (bool), ``nmpc_status`` (the solver's status), ``nmpc_iterations``,
    ``nmpc_solve_time`` (s, wall clock) and ``nmpc_cpu_time`` (s); :attr:`last_stats` the last solve's
    CasADi statistics (its ``t_proc_*`` timers).
    """

    uses_control_dt = True

    def __init__(self, mission, settings: NMPCSettings | None = None, action_scale=None, params=None,
                 control_dt=0.05, duration=None, fallback_gains: GeometricGains | None = None, thrusters=None,
                 preview=()):  # fmt: skip
        super().__init__(mission, action_scale, params)
        if thrusters is not None and not isinstance(thrusters, ThrusterSet):
            raise ValueError(f"thrusters must be an auv_gym.thrusters.ThrusterSet or None, got {thrusters!r}")
        self.thrusters = thrusters
        self.preview = tuple(positive_number(h, "preview horizon", "s") for h in preview)
        if self.preview and (self.attitude_only or list(self.preview) != sorted(set(self.preview))):
            raise ValueError(f"preview must be distinct increasing horizons (s) on an SE(3) mission, got {preview!r}")
        if self.mission.reference is None:  # pragma: no cover - every Mission has one
            raise ValueError("mission: the NMPC needs the mission's reference")
        settings = NMPCSettings() if settings is None else settings
        if not isinstance(settings, NMPCSettings):
            raise ValueError(f"settings must be NMPCSettings, got {type(settings).__name__}")
        self.settings = settings
        self.control_dt = positive_number(control_dt, "control_dt", "s")
        self.duration = self.mission.duration if duration is None else positive_number(duration, "duration", "s")
        if fallback_gains is None:
            which = "tuned" if has_tuned_gains(self.mission.gains) else "thesis"
            fallback_gains = load_gains(self.mission.gains, which)
        self.fallback_gains = fallback_gains
        self.model = PredictionModel(self.params, self.action_scale, self.attitude_only, thrusters)
        self._lag_size = 0 if thrusters is None else thrusters.n
        if thrusters is not None:
            self._control_lag_factors = thrusters.lag_factors(self.control_dt)
        steps = [settings.step] * settings.horizon
        self.node_times = np.concatenate([[0.0], np.cumsum(steps)])
        self._build(steps)
        self.last_info: dict = {}

    @classmethod
    def for_env(cls, env, thrusters: bool = False, **kwargs):
        """The controller for the mission, limits, layout, control interval and duration of ``env``; with
        ``thrusters``, on the env's thrusters (the env must be in ``action_mode="thrusters"``). On AUVTrack-v0
        it reads the reference from the observation's preview; ``ValueError`` if the env has none."""
        core = env_core(env)
        if getattr(core, "references", None) is not None:
            if not core.preview:
                raise ValueError("preview_horizons: the nmpc controller reads AUVTrack-v0's reference from the "
                                 "observation's preview, and this env has none; make it with preview_horizons, "
                                 "e.g. the default (0.5, 1.0, 2.0)")  # fmt: skip
            kwargs.setdefault("preview", core.preview)
        if thrusters:
            if core.action_mode != "thrusters":
                raise ValueError(f"thrusters: the env must be in action_mode='thrusters' (one command per thruster), "
                                 f"not {core.action_mode!r}")  # fmt: skip
            kwargs.setdefault("thrusters", core.vehicle.thrusters)
        kwargs.setdefault("duration", core.duration)
        vehicle, gains = core.options["vehicle"], core.mission.gains  # the fallback: the vehicle's own tuned law
        which = "tuned" if has_tuned_gains(gains, vehicle) else "thesis"
        kwargs.setdefault("fallback_gains", load_gains(gains, which, vehicle))
        return super().for_env(core, **kwargs)

    # --- the problem -------------------------------------------------------------------------------

    def _cost_terms(self):
        reward = SO3_REWARD if self.attitude_only else SE3_REWARD
        weights, scales = reward.arrays()
        return weights, scales, reward.effort * self.settings.effort_scale

    def _residuals(self, ca, s, ref) -> list:
        """The reward's error terms of state ``s`` against the node's reference parameters ``ref``, as
        (w_j, r_j) pairs with |r_j| = e_j / s_j (the normalised error vector; the attitude's is
        vec(R - R_r) / (sqrt(2) s_att), whose squared norm is e_att^2 / s_att^2)."""
        weights, scales, _ = self._cost_terms()
        b, R, nu, Om = self.model.split(s)
        b_r, R_r, nu_r, Om_r = ref[0:3], ca.reshape(ref[3:12], 3, 3).T, ref[12:15], ref[15:18]
        Q = R_r.T @ R
        x = R_r.T @ (b - b_r)
        nu_t = nu_r + _cross(ca, Om_r, x)
        v = nu - Q.T @ nu_t
        omega = Om - Q.T @ Om_r
        errors = (x, ca.reshape(R - R_r, 9, 1) / np.sqrt(2.0), v, omega)
        return [(w, e / sc) for w, sc, e in zip(weights, scales, errors, strict=True) if w > 0]

    def _build(self, steps):
        ca = _import_casadi()
        m, N = self.model, self.settings.horizon
        nx, nu = m.nx, m.nu
        _, _, effort = self._cost_terms()
        F = m.step_function(self.settings.step, self.settings.substeps)
        S = [ca.SX.sym(f"s{k}", nx) for k in range(N + 1)]
        U = [ca.SX.sym(f"u{k}", nu) for k in range(N)]
        P = ca.SX.sym("p", nx + REF_PARAMS * (N + 1))
        s0 = P[0:nx]
        refs = [P[nx + REF_PARAMS * k : nx + REF_PARAMS * (k + 1)] for k in range(N + 1)]
        # The error cost is sum_b c_b w_b rho(|r_b|^2) over residual blocks r_b (the nodes' normalised errors).
        blocks = []  # (c_b * w_b, r_b)
        effort_cost = 0
        constraints = [S[0] - s0]
        for k in range(N):
            c_k = steps[k] / self.control_dt
            effort_cost += c_k * effort * ca.sumsqr(U[k]) / nu
            blocks += [(c_k * w, r) for w, r in self._residuals(ca, S[k + 1], refs[k + 1])]
            constraints.append(S[k + 1] - F(S[k], U[k]))
        blocks += [(self.settings.terminal_weight * w, r) for w, r in self._residuals(ca, S[N], refs[N])]
        delta = self.settings.huber_delta
        cost = effort_cost + sum(c * _pseudo_huber(ca, ca.sumsqr(r), delta) for c, r in blocks)
        # Decision vector: s_0, u_0, s_1, u_1, ..., s_N (the banded order sparse solvers like).
        w = []
        for k in range(N):
            w += [S[k], U[k]]
        w.append(S[N])
        W = ca.vertcat(*w)
        self._nw = N * (nx + nu) + nx
        self._ng = (N + 1) * nx
        self._u_index = np.array([k * (nx + nu) + nx + j for k in range(N) for j in range(nu)]).reshape(N, nu)
        self._s_index = np.array([k * (nx + nu) + j for k in range(N + 1) for j in range(nx)]).reshape(N + 1, nx)
        lbw = np.full(self._nw, -np.inf)
        ubw = np.full(self._nw, np.inf)
        lower, upper = m.control_bounds
        lbw[self._u_index], ubw[self._u_index] = lower, upper
        box = STATE_BOX[self.attitude_only]
        if self.thrusters is not None:  # the lagged thrusts, normalised: inside the control bounds on any path
            box = np.concatenate([box, np.full(self.thrusters.n, LAG_STATE_BOX)])
        # Loose boxes on the predicted states keep the solver's trial points where RK4 stays finite (an unbounded
        # trial step overflowed to NaN); the env terminates far inside them (docs/nmpc.md).
        for k in range(1, N + 1):
            index = self._s_index[k]
            lbw[index], ubw[index] = -box, box
        self._bounds = dict(lbx=lbw, ubx=ubw, lbg=0.0, ubg=0.0)
        nlp = {"x": W, "p": P, "f": cost, "g": ca.vertcat(*constraints)}
        # IPOPT solves the cold starts in either mode: full SQP steps from a guess far from the optimum diverged
        # (NaN within 10 iterations from the thesis' initial error); RTI then tracks the converged solution.
        self._cold_solver = ca.nlpsol("nmpc_ipopt", "ipopt", nlp, self._ipopt_options())
        if self.settings.solver == "ipopt":
            self._solver = self._cold_solver
        else:
            hess = self._gauss_newton_hessian(ca, W, P, nlp["g"], blocks, effort_cost)
            self._solver = ca.nlpsol("nmpc_rti", "sqpmethod", nlp, self._sqp_options(hess))
        self._step = F

    def _ipopt_options(self) -> dict:
        opts = {"print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                "ipopt.max_iter": self.settings.max_iter, "ipopt.tol": self.settings.tol,
                "ipopt.warm_start_init_point": "yes", "ipopt.mu_init": self.settings.mu_init,
                "ipopt.acceptable_tol": self.settings.acceptable_tol, "ipopt.acceptable_iter": 2}  # fmt: skip
        if self.settings.jit:
            opts.update(jit=True, compiler="shell", jit_options={"flags": ["-O1"], "verbose": False})
        if self.settings.max_wall_time is not None:
            opts["ipopt.max_wall_time"] = self.settings.max_wall_time
        return opts

    def _sqp_options(self, hess) -> dict:
        """sqpmethod's options: ``sqp_iterations`` full steps (no line search, as RTI takes them), quiet."""
        qp_options = {"error_on_fail": False}
        if self.settings.qp_solver == "qrqp":
            qp_options["print_iter"] = False
            qp_options["print_header"] = False
        elif self.settings.qp_solver == "osqp":
            qp_options["osqp"] = {"verbose": False, "eps_abs": 1e-6, "eps_rel": 1e-6, "polish": True}
        elif self.settings.qp_solver == "qpoases":
            qp_options["printLevel"] = "none"
        opts = {"qpsol": self.settings.qp_solver, "qpsol_options": qp_options, "max_iter_ls": 0,
                "max_iter": self.settings.sqp_iterations, "tol_pr": self.settings.tol, "tol_du": self.settings.tol,
                "print_time": False, "print_header": False, "print_iteration": False, "print_status": False,
                "error_on_fail": False}  # fmt: skip
        if hess is not None:
            opts["hess_lag"] = hess
        else:
            opts["convexify_strategy"] = "regularize"
        return opts

    def _gauss_newton_hessian(self, ca, W, P, g, blocks, effort_cost):
        """A positive semidefinite Hessian of the cost alone, as sqpmethod's ``hess_lag`` (None for
        ``hessian="exact"``): the dynamics' second derivatives, the bulk of the exact Hessian's cost, are
        left out. Per residual block r_b (cost c_b rho(|r_b|^2)):

        - ``"reweighted"``: 2 c_b rho'(|r_b|^2) J_b^T J_b, the Hessian of the quadratic that majorises rho
          at the current |r_b|^2 (rho is concave in |r|^2), as iteratively reweighted least squares uses;
        - ``"gauss-newton"``: J_b^T (d^2 rho(|r|^2) / dr^2) J_b, the generalised Gauss-Newton Hessian, whose
          curvature along r_b is rho'' (near zero in the tracking regime, where rho is nearly linear).
        """
        hessian = self.settings.hessian
        if hessian == "exact":
            return None
        delta = self.settings.huber_delta
        H = ca.hessian(effort_cost, W)[0] + HESSIAN_REGULARISATION * ca.SX.eye(W.numel())
        for c, rb in blocks:
            J = ca.jacobian(rb, W)
            if hessian == "reweighted":
                H += (c / ca.sqrt(delta**2 + ca.sumsqr(rb))) * (J.T @ J)  # 2 rho'(z2) = 1 / sqrt(delta^2 + z2)
            else:
                z = ca.SX.sym("r", rb.numel())
                curvature = ca.Function("rho_rr", [z], [ca.hessian(_pseudo_huber(ca, ca.sumsqr(z), delta), z)[0]])
                H += c * (J.T @ curvature(rb) @ J)
        lam_f, lam_g = ca.SX.sym("lam_f"), ca.SX.sym("lam_g", g.numel())
        return ca.Function("nmpc_hessian", [W, P, lam_f, lam_g], [lam_f * H])

    # --- one control step --------------------------------------------------------------------------

    def reference_rows(self, t: float) -> np.ndarray:
        """The reference parameters (N + 1, 18) at the nodes t + s_k, held after the duration."""
        times = np.minimum(t + self.node_times, self.duration)
        ref = self.mission.reference(times)
        return np.concatenate([ref["b"], ref["R"].reshape(-1, 9), ref["nu"], ref["Omega"]], axis=1)

    def preview_reference_rows(self, f: dict, obs: np.ndarray, i: int) -> tuple[dict, np.ndarray]:
        """Vehicle ``i``'s reference from its observation alone (AUVTrack-v0): (the reference now, batched
        (1, ...), and the node rows (N + 1, 18) for :meth:`solve`).

        The frame: the vehicle at b = 0 with an attitude R whose R^T e3 is the observed gravity direction g, its
        yaw arbitrary (the model and the cost are invariant under translations and rotations about e3). In it
        the reference now is R_r = R Q^T, b_r = -R_r x (from the errors), nu_r and Omega_r as observed, and at
        each preview horizon h the pose b_r = R p_h, R_r = R P_h (P_h projected onto SO(3): float32, clipped).
        Between the knots (0 and the horizons): the position a cubic Hermite spline (the derivative at 0 the
        observed velocity R_r nu_r, inside centred differences, at the last knot the last segment's), the
        attitude the geodesic of each segment at its constant body rate; beyond the last horizon both are
        extrapolated at the last knot's velocity and the last segment's rate. The nodes' nu_r is R_r^T of the
        spline's derivative, their Omega_r the segment's rate."""
        from scipy.interpolate import CubicHermiteSpline

        R = _frame_from_gravity(f["g"][i])
        R_r0 = R @ f["Q"][i].T
        knots = np.array((0.0, *self.preview))
        positions = [-R_r0 @ f["x"][i]]
        attitudes = [R_r0]
        for h in self.preview:
            positions.append(R @ obs[i, self.fields[f"b_r+{h:g}s"]])
            attitudes.append(R @ so3.project(obs[i, self.fields[f"R_r+{h:g}s"]].reshape(3, 3)))
        positions = np.array(positions)
        slopes = np.empty_like(positions)
        slopes[0] = R_r0 @ f["nu_r"][i]
        slopes[1:-1] = (positions[2:] - positions[:-2]) / (knots[2:] - knots[:-2])[:, None]
        slopes[-1] = (positions[-1] - positions[-2]) / (knots[-1] - knots[-2])
        spline = CubicHermiteSpline(knots, positions, slopes, axis=0)
        T = self.node_times
        inside = np.minimum(T, knots[-1])
        b = spline(inside) + (T - inside)[:, None] * slopes[-1]
        db = np.where((T > knots[-1])[:, None], slopes[-1], spline(inside, 1))
        rates = np.array([so3.log(attitudes[j].T @ attitudes[j + 1]) / (knots[j + 1] - knots[j])
                          for j in range(len(knots) - 1)])  # fmt: skip
        segment = np.clip(np.searchsorted(knots, T, side="right") - 1, 0, len(knots) - 2)
        R_nodes = np.array(attitudes)[segment] @ so3.exp((T - knots[segment])[:, None] * rates[segment])
        nu = np.einsum("kji,kj->ki", R_nodes, db)
        rows = np.concatenate([b, R_nodes.reshape(-1, 9), nu, rates[segment]], axis=1)
        ref0 = {"b": positions[:1], "R": R_r0[None], "nu": f["nu_r"][i : i + 1], "Omega": f["Omega_r"][i : i + 1]}
        return ref0, rows

    def _fallback_forces(self, f: dict) -> tuple[np.ndarray, np.ndarray]:
        return geometric_control_from_errors(
            f["x"], f["Q"], f["v"], f["omega"], f["g"], f["nu_r"], f["Omega_r"], f["dnu_r"], f["dOmega_r"],
            self.params, self.fallback_gains, self.attitude_only,
        )  # fmt: skip

    def _normalised(self, force, torque) -> np.ndarray:
        u = torque if self.attitude_only else np.concatenate([force, torque], axis=1)
        return np.clip(u / self.action_scale, -1.0, 1.0)

    def _fallback_actions(self, f: dict) -> tuple[np.ndarray, np.ndarray]:
        """(the fallback law's actions (n, action dim), its controls (n, nu) for the cold guess). Thruster mode:
        the law's float32 actions (as the geometric controller returns them) times the wrench limits, through the
        allocator with uniform scaling (``geometric+alloc`` exactly); its controls, the steady thrusts normalised."""
        actions = self._normalised(*self._fallback_forces(f))
        if self.thrusters is None:
            return actions, actions
        wrench = actions.astype(np.float32).astype(np.float64) * self.action_scale
        if self.attitude_only:
            wrench = np.concatenate([np.zeros_like(wrench), wrench], axis=1)
        allocation = allocate(self.thrusters, wrench, "scale")
        return allocation.commands, allocation.thrust / self.model.thrust_scale

    def _applied(self, controls: np.ndarray) -> np.ndarray:
        """The action of a solution's first controls: clipped to the box (wrench mode), or the commands of the
        thrusts (clipped to the thrust limits, through the inverse thrust curve: thruster mode)."""
        if self.thrusters is None:
            return np.clip(controls, -1.0, 1.0)
        lower, upper = self.thrusters.limits
        thrust = np.clip(controls * self.model.thrust_scale, lower, upper)
        return np.clip(command_for_thrust(self.thrusters, thrust[None])[0], -1.0, 1.0)

    def _advance_lag(self, lag: np.ndarray, commands: np.ndarray) -> np.ndarray:
        """The lagged thrusts (n, thrusters), normalised, one control step after ``commands``: the env's lag
        (:func:`~auv_gym.thrusters.advance_thrust` of the commands' steady thrusts) replayed, from zero at an
        episode's start as the env resets it; exact on the nominal thrusters, and a failure (which scales the
        thrust after the lag) leaves it exact too. The observation has no thrust: the controller keeps this."""
        target = steady_thrust(self.thrusters, commands) / self.model.thrust_scale
        return advance_thrust(lag, target, self._control_lag_factors)

    def _cold_start(self, s0: np.ndarray, u0: np.ndarray) -> np.ndarray:
        """An initial guess: the fallback law's action ``u0`` at ``s0`` held over the horizon, every node at
        ``s0`` (``cold_guess="hold"``) or the action rolled out in the prediction model (``"rollout"``). Held,
        not re-evaluated along the rollout: the law's stiff gains sampled at the coarse prediction step would
        be unstable (an explicit rollout overflowed)."""
        w = np.empty(self._nw)
        s = s0
        for k in range(self.settings.horizon):
            w[self._s_index[k]] = s
            w[self._u_index[k]] = u0
            if self.settings.cold_guess == "rollout":
                s = np.asarray(self._step(s, u0)).ravel()
        w[self._s_index[-1]] = s
        return w

    def _shift_nodes(self, values: np.ndarray) -> np.ndarray:
        """Node values (N + 1, d) advanced by one control step: interpolated in time, the last held."""
        T = self.node_times
        q = np.minimum(T + self.control_dt, T[-1])
        return np.stack([np.interp(q, T, values[:, j]) for j in range(values.shape[1])], axis=1)

    def _shift_intervals(self, values: np.ndarray) -> np.ndarray:
        """Interval values (N, d) (piecewise constant) advanced by one control step, the last held."""
        T = self.node_times
        q = np.minimum(T[:-1] + self.control_dt, T[-1])
        k = np.clip(np.searchsorted(T[:-1], q, side="right") - 1, 0, len(values) - 1)
        return values[k]

    def _shifted(self, memory: np.ndarray, s0: np.ndarray) -> dict:
        """The initial guess from the previous solution (``memory``: w, lam_x, lam_g), advanced by one
        control step, with node 0 set to the measured state ``s0``."""
        nw, nx = self._nw, self.model.nx
        w_prev, lam_x_prev, lam_g_prev = memory[:nw], memory[nw : 2 * nw], memory[2 * nw :]
        guess = {"x0": np.empty(nw), "lam_x0": np.empty(nw)}
        for out, prev in ((guess["x0"], w_prev), (guess["lam_x0"], lam_x_prev)):
            out[self._s_index] = self._shift_nodes(prev[self._s_index])
            out[self._u_index] = self._shift_intervals(prev[self._u_index])
        guess["x0"][self._s_index[0]] = s0
        guess["lam_g0"] = self._shift_nodes(lam_g_prev.reshape(-1, nx)).ravel()
        return guess

    def solve(self, s0: np.ndarray, t: float, guess: dict, cold: bool = False, rows=None) -> tuple[np.ndarray, dict]:
        """One solve from the packed state ``s0`` at time ``t`` with the initial guess ``guess`` (``x0``
        and optionally the multipliers ``lam_x0``, ``lam_g0``): (the solution and its multipliers
        concatenated as the recurrent memory, {"success", "status", "iterations", "solve_time", "cpu_time"}).
        ``rows``: the reference at the nodes (N + 1, 18) (default: :meth:`reference_rows` at ``t``)."""
        rows = self.reference_rows(t) if rows is None else rows
        p = np.concatenate([s0, rows.ravel()])
        start, cpu = time.perf_counter(), time.process_time()
        solver = self._cold_solver if cold else self._solver
        result = solver(p=p, **guess, **self._bounds)
        elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
        stats = self.last_stats = solver.stats()
        status = stats.get("return_status", "unknown")
        memory = np.concatenate([np.asarray(result[k]).ravel() for k in ("x", "lam_x", "lam_g")])
        accepted = SUCCESS_STATUSES if solver is self._cold_solver else RTI_SUCCESS_STATUSES
        success = status in accepted and bool(np.all(np.isfinite(memory)))
        if self.settings.max_wall_time is not None and elapsed > self.settings.max_wall_time:
            success = False
        return memory, {"success": success, "status": status, "iterations": int(stats.get("iter_count", -1)),
                        "solve_time": elapsed, "cpu_time": cpu}  # fmt: skip

    def state_size(self) -> int:
        """The recurrent state's size per vehicle: a validity flag, (thruster mode) the lagged thrusts, the
        solution and its multipliers."""
        return 1 + self._lag_size + 2 * self._nw + self._ng

    def _initial_reference(self, f: dict, obs: np.ndarray, i: int, t: float) -> tuple[dict, np.ndarray | None]:
        """(the reference at the vehicle's time, batched (1, ...), and the node rows for :meth:`solve`): the
        mission's (rows None: :meth:`reference_rows`), or the preview's (:meth:`preview_reference_rows`)."""
        if not self.preview:
            return {key: value[None] for key, value in self.mission.reference(min(t, self.duration)).items()}, None
        return self.preview_reference_rows(f, obs, i)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Normalised actions and the new recurrent state for one observation (dim,) or a batch (N, dim)."""
        obs, single = self.as_batch(observation)
        f = self.parse(obs)
        n = obs.shape[0]
        memory = self.integral_state(state, episode_start, n, self.state_size())
        t = np.minimum(obs[:, self.fields["phase"]].ravel(), 1.0) * self.duration
        x = np.zeros((n, 3)) if self.attitude_only else f["x"]
        v = np.zeros((n, 3)) if self.attitude_only else f["v"]
        actions, fallback_controls = self._fallback_actions(f)
        info = {"nmpc_fallback": np.zeros(n, dtype=bool), "nmpc_status": [], "nmpc_iterations": np.zeros(n, int),
                "nmpc_solve_time": np.zeros(n), "nmpc_cpu_time": np.zeros(n)}  # fmt: skip
        lag, kept = slice(1, 1 + self._lag_size), slice(1 + self._lag_size, None)
        for i in range(n):
            ref0, rows = self._initial_reference(f, obs, i, t[i])
            Q = f["Q"][i : i + 1]
            s0 = self.model.pack(state_from_errors(ref0, x[i : i + 1], Q, v[i : i + 1], f["omega"][i : i + 1]))[0]
            s0 = np.concatenate([s0, memory[i, lag]])  # thruster mode: the lagged thrusts; else nothing
            valid = memory[i, 0] == 1.0
            guess = self._shifted(memory[i, kept], s0) if valid else {"x0": self._cold_start(s0, fallback_controls[i])}
            solution, report = self.solve(s0, t[i], guess, cold=not valid, rows=rows)
            info["nmpc_status"].append(report["status"])
            info["nmpc_iterations"][i] = report["iterations"]
            info["nmpc_solve_time"][i] = report["solve_time"]
            info["nmpc_cpu_time"][i] = report["cpu_time"]
            if report["success"]:
                actions[i] = self._applied(solution[self._u_index[0]])
                memory[i, 0], memory[i, kept] = 1.0, solution
            else:  # the geometric law's action (already in place); restart from a fresh guess next step
                info["nmpc_fallback"][i] = True
                memory[i, 0] = 0.0
        if self.thrusters is not None:
            memory[:, lag] = self._advance_lag(memory[:, lag], actions)
        self.last_info = info
        # Wrench mode: float32 as the other controllers; thruster commands float64, as the allocator's.
        actions = actions.astype(np.float32) if self.thrusters is None else actions
        return (actions[0], memory[0]) if single else (actions, memory)

    def step_report(self) -> dict:
        """Per-vehicle diagnostics of the last ``predict`` (see :attr:`last_info`), which the evaluation
        collects each step and hands to :meth:`episode_statistics`."""
        info = self.last_info
        return {"fallback": info["nmpc_fallback"].astype(float), "solve_time": info["nmpc_solve_time"],
                "cpu_time": info["nmpc_cpu_time"]}  # fmt: skip

    @staticmethod
    def episode_statistics(diagnostics) -> dict:
        """Per-episode arrays from the steps' ``(alive, step_report())`` pairs, each episode over its own
        steps: ``nmpc_fallbacks`` (steps that fell back), ``nmpc_solve_time_median`` and ``_p99`` (s,
        wall clock) and ``nmpc_cpu_time_median`` (s, this process's CPU time, less sensitive to load)."""
        alive = np.array([a for a, _ in diagnostics])
        values = {k: np.array([r[k] for _, r in diagnostics]) for k in diagnostics[0][1]}
        masked = {k: np.where(alive, v, np.nan) for k, v in values.items()}
        return {
            "nmpc_fallbacks": np.nansum(masked["fallback"], axis=0),
            "nmpc_solve_time_median": np.nanmedian(masked["solve_time"], axis=0),
            "nmpc_solve_time_p99": np.nanpercentile(masked["solve_time"], 99, axis=0),
            "nmpc_cpu_time_median": np.nanmedian(masked["cpu_time"], axis=0),
        }
