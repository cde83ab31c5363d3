"""A PID baseline on the same observations: what a user would try first.

Body-frame PID, isotropic gains, no model knowledge:

    force  = -kp_f e_b - kd_f v     - ki_f integral(e_b),   e_b = Q^T x (position error, body frame)
    torque = -kp_t zeta - kd_t omega - ki_t integral(zeta), zeta = log(Q) (rotation vector of Q)

The integrals are the policy's recurrent ``state`` (reset on ``episode_start``), with conditional
anti-windup: each integral is clamped so that its term alone never exceeds the actuator limit. Gains
are not hand-picked: ``baselines.tuning`` tunes them by the same procedure as the geometric gains.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from auv_gym import so3
from auv_gym.validation import nonnegative_number

from .base import ObservationPolicy


@dataclass(frozen=True)
class PIDGains:
    """Isotropic PID gains (force: N/m, N s/m, N/(m s); torque: Nm/rad, Nm s/rad, Nm/(rad s)), all >= 0."""

    kp_force: float = 100.0
    kd_force: float = 100.0
    ki_force: float = 10.0
    kp_torque: float = 20.0
    kd_torque: float = 20.0
    ki_torque: float = 1.0

    def __post_init__(self):
        for key, value in asdict(self).items():
            nonnegative_number(value, key)


class PIDController(ObservationPolicy):
    """Body-frame PID on the observation (see module docstring).

    Args:
        mission (Mission | str): mission (or name).
        gains: :class:`PIDGains` (default: this package's tuned gains for the mission and the vehicle whose
            parameters it carries, :func:`auv_gym.control.tuned_entry`, if shipped; else the defaults).
        control_dt (float): the env's control interval (s), for the integrals.
    """

    uses_control_dt = True

    def __init__(self, mission, gains: PIDGains | None = None, action_scale=None, params=None, control_dt=0.05):
        super().__init__(mission, action_scale, params)
        if gains is None:
            from auv_gym.control import tuned_entry

            tuned = tuned_entry("pid", self.mission)
            gains = PIDGains(**tuned["gains"]) if tuned else PIDGains()
        self.gains = gains
        self.control_dt = float(control_dt)

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs, single = self.as_batch(observation)
        f = self.parse(obs)
        n = obs.shape[0]
        integral = self.integral_state(state, episode_start, n)
        e_b = np.einsum("nji,nj->ni", f["Q"], f["x"])  # Q^T x
        zeta = so3.log(f["Q"])
        g = self.gains
        integral[:, :3] += e_b * self.control_dt
        integral[:, 3:] += zeta * self.control_dt
        limit = np.concatenate([np.full(3, np.inf), self.action_scale]) if self.attitude_only else self.action_scale
        ki = np.array([g.ki_force] * 3 + [g.ki_torque] * 3)
        bound = np.where(ki > 0, limit / np.maximum(ki, 1e-300), 0.0)
        integral = np.clip(integral, -bound, bound)  # anti-windup
        force = -g.kp_force * e_b - g.kd_force * f["v"] - g.ki_force * integral[:, :3]
        torque = -g.kp_torque * zeta - g.kd_torque * f["omega"] - g.ki_torque * integral[:, 3:]
        return self.to_actions(force, torque, single), (integral[0] if single else integral)
