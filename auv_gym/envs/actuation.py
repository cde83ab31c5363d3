"""Thruster actions (``action_mode="thrusters"``): per-vehicle thruster state and the commands-to-wrench step.

Per control step, for every vehicle at once (:func:`thruster_inputs`, one compiled call):

1. each command clipped to [-1, 1] (the action space);
2. its steady thrust from the thruster's curve, deadband and limit, and whether it saturates
   (:func:`auv_gym.thrusters.steady_thrust_kernel`);
3. the thrust t follows it through the exact first-order lag; what is held over the control interval
   is the lagged thrust's mean over it, T + (t - T)(tau / dt)(1 - exp(-dt / tau))
   (:func:`auv_gym.thrusters.mean_thrust`), so the physics receives the lag's exact impulse whatever
   tau / control_dt (the BlueROV2's tau = 0.03 s is shorter than the 0.05 s interval: the end value
   would hide most of the lag); then the state advances, t <- T + (t - T) exp(-control_dt / tau)
   (:func:`auv_gym.thrusters.advance_thrust_kernel`);
4. a failed or weakened thruster delivers its health factor times that mean thrust
   (:func:`auv_gym.thrusters.health_kernel`, the ``thruster_failure`` disturbance's per-vehicle table);
5. the body wrench B (health t) (:func:`auv_gym.thrusters.wrench_kernel`) is the physics' input.

The kernels are the model layer's, so thruster mode computes what ``auv_gym.thrusters``' numpy functions
compute, bit for bit (its tests hold the twins to that).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..thrusters import ThrusterSet, advance_thrust_kernel, health_kernel, steady_thrust_kernel, wrench_kernel


@njit(cache=True, error_model="numpy")
def thruster_inputs(a, table, factors, mean_factors, B, t, onset, factor, commands, target, health, thrust,
                    delivered, sat, wrench, attitude_only, force, torque):  # fmt: skip
    """One control step of thruster actions ``a`` (N, n) for every vehicle (see the module docstring):
    updates ``thrust`` (N, n, the lag's state), ``delivered`` (N, n, health times the step's mean thrust),
    ``sat`` (N, n)
    and the applied ``force`` and ``torque`` (N, 3) (the attitude-only plant: the torque only). The times
    ``t`` (N,) are the step's start; ``commands``, ``target``, ``health`` (N, n) and ``wrench`` (N, 6) are
    scratch. Returns False, changing nothing, if an action is not finite."""
    N, n = a.shape
    for i in range(N):
        for j in range(n):
            if not math.isfinite(a[i, j]):
                return False
    for i in range(N):
        for j in range(n):
            commands[i, j] = min(max(a[i, j], -1.0), 1.0)
    steady_thrust_kernel(table, commands, target, sat)
    health_kernel(t, onset, factor, health)
    for i in range(N):
        for j in range(n):
            mean = target[i, j] + (thrust[i, j] - target[i, j]) * mean_factors[j]
            delivered[i, j] = health[i, j] * mean
    advance_thrust_kernel(thrust, target, factors)
    wrench_kernel(B, delivered, wrench)
    for i in range(N):
        for k in range(3):
            if not attitude_only:
                force[i, k] = wrench[i, k]
            torque[i, k] = wrench[i, 3 + k]
    return True


class ThrusterState:
    """The thrusters of N vehicles: the lag's state (the delivered thrust before failure), what reached
    the water, which thrusters saturated, and each vehicle's failure table.

    Args:
        thrusters: the vehicle's :class:`~auv_gym.thrusters.ThrusterSet`.
        num_envs: N.
        control_dt: the control interval (s), over which each lag step is taken.
        attitude_only: the attitude-only plant (translation locked: only the torque is applied).
    """

    def __init__(self, thrusters: ThrusterSet, num_envs: int, control_dt: float, attitude_only: bool):
        self.thrusters = thrusters
        n = thrusters.n
        self.table = np.ascontiguousarray(thrusters.packed())
        self.B = np.ascontiguousarray(thrusters.B)
        self.factors = thrusters.lag_factors(control_dt)
        self.mean_factors = thrusters.mean_lag_factors(control_dt)
        self.attitude_only = bool(attitude_only)
        self.thrust = np.zeros((num_envs, n))
        """The lag's state: each thruster's thrust (N), before the failure factor."""
        self.delivered = np.zeros((num_envs, n))
        """What each thruster delivered over the latest control step (N): health times the mean thrust."""
        self.saturated = np.zeros((num_envs, n), dtype=bool)
        """Whether each thruster's latest command asked for at least its limit."""
        self.onset = np.full((num_envs, n), np.inf)
        """Each thruster's failure onset (s; inf: never), per vehicle (the failure disturbance sets it)."""
        self.factor = np.ones((num_envs, n))
        """Each thruster's thrust factor from its onset on (1: healthy)."""
        self._scratch = (np.empty((num_envs, n)), np.empty((num_envs, n)), np.empty((num_envs, n)),
                         np.empty((num_envs, 6)))  # fmt: skip

    def reset(self, index) -> None:
        """The vehicles ``index`` start an episode: thrusters at rest (zero thrust), none saturated."""
        self.thrust[index] = 0.0
        self.delivered[index] = 0.0
        self.saturated[index] = False

    def apply(self, a, t, force, torque) -> bool:
        """Commands ``a`` (N, n) over one control step starting at times ``t`` (N,): the applied wrench into
        ``force`` and ``torque`` (N, 3). False, changing nothing, for a non-finite command."""
        commands, target, health, wrench = self._scratch
        return thruster_inputs(a, self.table, self.factors, self.mean_factors, self.B, t, self.onset, self.factor,
                               commands, target, health, self.thrust, self.delivered, self.saturated, wrench,
                               self.attitude_only, force, torque)  # fmt: skip
