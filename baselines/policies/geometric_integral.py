"""The thesis' geometric law plus integral action, with saturation-aware anti-windup.

The law is the thesis' (5.7)-(5.8) (or (4.8) on the attitude mission), :func:`geometric_control_from_errors`,
plus integral action on the position and attitude errors (body force and torque, N and Nm; see docs/model.md):

    phi = phi_geo - Q^T K_ix z_x,   z_x = int x dt,     x = R_r^T (b - b_r)                    (reference frame)
    tau = tau_geo - K_iQ z_Q,       z_Q = int e_Q dt,   e_Q = Phi' vee(K Q - Q^T K) = -Phi' S(Q)   (body frame)

e_Q is the gradient of the thesis' attitude potential Phi(tr(K - KQ)): the law's own attitude term is
``+Phi' S(Q) = -e_Q``, so e_Q is the attitude error exactly as the law weighs it (for small angles
e_Q ~ Phi' (tr(K) I - K) log(Q)), and with K_iQ = I / T the torque's spring becomes the PI
``-(e_Q + int e_Q dt / T)``. Likewise the integral of x joins the position spring ``-Q^T N x`` in the
frame where N acts: with K_ix = N / T it reads ``-Q^T N (x + int x dt / T)``.

Why these frames: a bias constant in the world (a net buoyancy error, the drag of a mean current) is
constant in the reference frame whenever the reference attitude is constant (heave, surge, the survey's
legs), so one constant z_x cancels it however the vehicle's attitude wanders; integrating the body-frame
error Q^T x instead (as the PID does) would need a new integral each time the vehicle turns. The attitude
biases (a centre-of-buoyancy error, a torque disturbance) are body torques, and e_Q is a body vector.

Anti-windup (conditional integration, per body axis of the command): the recurrent ``state`` holds the
integral actions a_x = K_ix z_x (N, reference frame) and a_Q = K_iQ z_Q (Nm, body frame), i.e. the
integrators times their constant gains, which makes the per-axis rule exact for any gain matrices. Each
step, the increment's effect on the body command is d = -(Q^T K_ix x, K_iQ e_Q) dt; with u the command of
this step's law and the integral so far, axis j is not integrated when ``|u_j| >= limit_j`` (saturated at
the actuator limit) and ``u_j d_j > 0`` (the increment would push it further beyond); the other axes,
and an increment that unwinds, integrate. The state is reset on ``episode_start``, as the PID's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from auv_gym.control import GeometricGains, attitude_potential_gradient
from auv_gym.validation import positive_number, spd_matrix

from .geometric import GeometricController

ZERO = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class GeometricIntegralGains(GeometricGains):
    """The geometric gains (see :class:`~auv_gym.control.GeometricGains`) plus the integral gains.

    Attributes:
        K_ix: position integral gain (3-vector read as a diagonal, or 3x3), symmetric positive
            semi-definite, N/(m s); acts in the reference frame, as N does. Unused on the attitude mission.
        K_iQ: attitude integral gain (3-vector or 3x3), symmetric positive semi-definite, 1/s (it
            integrates the torque-valued e_Q, so K_iQ = I / T has integral time T).

    With both zero the controller is the thesis' law, bit for bit.
    """

    K_ix: tuple = ZERO
    K_iQ: tuple = ZERO

    def __post_init__(self):
        super().__post_init__()
        for name in ("K_ix", "K_iQ"):
            object.__setattr__(self, name, spd_matrix(getattr(self, name), name, allow_zero=True))

    @classmethod
    def from_geometric(cls, gains: GeometricGains, K_ix=ZERO, K_iQ=ZERO) -> GeometricIntegralGains:
        """``gains`` (a :class:`GeometricGains`) with the integral gains ``K_ix``, ``K_iQ`` added."""
        base = {k: getattr(gains, k) for k in ("L_Omega", "K", "L_nu", "N", "phi_slope")}
        return cls(**base, K_ix=K_ix, K_iQ=K_iQ)

    def to_dict(self) -> dict:
        """Plain-list form (for JSON/YAML); ``GeometricIntegralGains(**d)`` rebuilds it."""
        return {**super().to_dict(), "K_ix": self.K_ix.tolist(), "K_iQ": self.K_iQ.tolist()}


def attitude_integrand(Q, gains: GeometricGains) -> np.ndarray:
    """e_Q = -Phi' S(Q) (batched (N, 3, 3) -> (N, 3), Nm): the attitude error the law's torque weighs."""
    return -gains.phi_slope * attitude_potential_gradient(Q, gains.K)


class GeometricIntegralController(GeometricController):
    """The geometric law plus integral action with anti-windup (see the module docstring).

    Args:
        mission (Mission | str): mission (or name) whose nominal model is used.
        gains: :class:`GeometricIntegralGains` (default: this package's tuned ``geometric-integral``
            gains for the mission and the vehicle whose parameters it carries, if shipped, else the thesis'
            gains with zero integral gains).
        action_scale (array_like | None): actuator limits per action component (default: the env's); the anti-windup
            treats a command at or beyond them as saturated.
        params (VehicleParams | None): the nominal model the law assumes (default: the mission's).
        control_dt (float): the env's control interval (s), for the integrals.

    ``predict``'s ``state`` is the (6,) or (N, 6) array (a_x, a_Q) of integral actions; pass back what it returns.
    """

    uses_control_dt = True

    def __init__(self, mission, gains: GeometricIntegralGains | None = None, action_scale=None, params=None,
                 control_dt=0.05):  # fmt: skip
        super().__init__(mission, None, action_scale, params)
        if gains is None:
            from auv_gym.control import tuned_entry

            tuned = tuned_entry("geometric-integral", self.mission)
            thesis = GeometricGains.thesis(self.mission.gains)
            gains = GeometricIntegralGains(**tuned["gains"]) if tuned else GeometricIntegralGains.from_geometric(thesis)
        if not isinstance(gains, GeometricIntegralGains):
            raise ValueError(f"gains must be GeometricIntegralGains, got {type(gains).__name__}")
        self.gains = gains
        self.control_dt = positive_number(control_dt, "control_dt", "s")
        # A zero gain adds nothing: skipping it keeps the output the thesis law's to the bit (signed zeros too).
        self._integrates_x = not self.attitude_only and bool(np.any(gains.K_ix))
        self._integrates_Q = bool(np.any(gains.K_iQ))

    @staticmethod
    def tuned_gains(mission) -> GeometricIntegralGains:
        """This package's tuned gains for ``mission`` (``auv_gym/tuned_gains.json``; a mission, its name or a
        core: the entries of the vehicle flying it, :func:`auv_gym.control.tuned_entry`); ``ValueError`` if
        none ship for it."""
        from auv_gym.control import DEFAULT_VEHICLE, TUNED_GAINS_FILE, tuned_entry, vehicle_of
        from auv_gym.missions import get_mission

        tuned = tuned_entry("geometric-integral", mission)
        if tuned is None:
            name = get_mission(mission.mission if hasattr(mission, "vehicle") else mission).name
            vehicle = vehicle_of(mission)
            flag = "" if vehicle == DEFAULT_VEHICLE else f" --method optuna --vehicle {vehicle}"
            raise ValueError(f"no tuned geometric-integral gains for {name!r} (vehicle {vehicle!r}) in "
                             f"{TUNED_GAINS_FILE}; run auv-gym tune{flag} --controllers "
                             f"geometric-integral --missions {name} --out {TUNED_GAINS_FILE}")  # fmt: skip
        return GeometricIntegralGains(**tuned["gains"])

    @classmethod
    def tuned(cls, mission, **kwargs) -> GeometricIntegralController:
        """The controller with this package's tuned gains (:meth:`tuned_gains`). ``kwargs``: the
        constructor's other arguments."""
        return cls(mission, gains=cls.tuned_gains(mission), **kwargs)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        """Normalised actions and the new integral state for one observation (dim,) or a batch (N, dim)."""
        obs, single = self.as_batch(observation)
        f = self.parse(obs)
        n = obs.shape[0]
        integral = self.integral_state(state, episode_start, n)
        force, torque = self.forces(f)
        Q = f["Q"]
        QT = np.swapaxes(Q, -1, -2)
        dt = self.control_dt
        if self._integrates_x:
            a_x = integral[:, :3]
            u = force - np.einsum("nij,nj->ni", QT, a_x)
            w = f["x"] @ self.gains.K_ix.T * dt  # K_ix x dt, reference frame
            hold = _holds(u, -np.einsum("nij,nj->ni", QT, w), self.action_scale[:3])
            # Remove the held body components of the increment; the others integrate unchanged.
            held = np.einsum("nij,nj->ni", Q, np.where(hold, np.einsum("nij,nj->ni", QT, w), 0.0))
            a_x += w - held
            force = force - np.einsum("nij,nj->ni", QT, a_x)
        if self._integrates_Q:
            a_Q = integral[:, 3:]
            u = torque - a_Q
            w = attitude_integrand(Q, self.gains) @ self.gains.K_iQ.T * dt  # K_iQ e_Q dt, body frame
            a_Q += np.where(_holds(u, -w, self.action_scale[-3:]), 0.0, w)
            torque = torque - a_Q
        return self.to_actions(force, torque, single), (integral[0] if single else integral)


def _holds(u, increment, limit) -> np.ndarray:
    """Axes (N, 3) whose command ``u`` is saturated (|u| >= limit) and which ``increment`` (the integral's
    change of the command) would drive further beyond the limit."""
    return (np.abs(u) >= limit) & (u * increment > 0)
