"""The thruster model of docs/thrusters.md in JAX: commands to a body wrench, with the thrusters' state.

The same chain as thruster mode of the Gymnasium envs (:mod:`auv_gym.envs.actuation`), per control step:

1. each command clipped to [-1, 1];
2. its steady thrust from the curve, deadband and limit (:func:`steady_thrust`,
   :func:`auv_gym.thrusters.steady_thrust_kernel`), and whether it saturates;
3. the thrust t follows it through the exact first-order lag; what is held over the control interval is
   the lagged thrust's mean over it, T + (t - T)(tau / dt)(1 - exp(-dt / tau)) (:func:`mean_lag_factors`),
   the lag's exact impulse, and the lag's state moves on to T + (t - T) exp(-dt / tau)
   (:func:`advance_thrust`);
4. a failed or weakened thruster delivers its health factor times that mean thrust (:func:`health`);
5. the body wrench B (health mean) (:func:`wrench`) drives the physics (:func:`auv_gym.jax.step`).

It reads the same table as the numba kernels: :meth:`auv_gym.thrusters.ThrusterSet.packed` and
:attr:`~auv_gym.thrusters.ThrusterSet.B`, converted once by :meth:`Thrusters.from_set`, so no figure of
a thruster is typed twice. ``tests/test_jax_thrusters.py`` holds it to the numba env's thruster mode.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..integrators import DEFAULT_INTEGRATOR
from ..params import ODIN
from ..thrusters import T_DEADBAND, T_FWD, T_MAX_FWD, T_MAX_REV, T_REV, T_TAU, ThrusterSet
from .physics import step


class Thrusters(NamedTuple):
    """A vehicle's thrusters as arrays (a pytree: differentiate with respect to any field).

    Fields: ``table`` (n, T_SIZE), the packed per-thruster row of
    :meth:`auv_gym.thrusters.ThrusterSet.packed` (curves, deadband, time constant, limits); ``B`` (6, n),
    the allocation matrix; ``onset`` (n,), each thruster's failure onset (s; inf: never) and ``factor``
    (n,), the thrust fraction it keeps from then on (1: healthy), as the ``thruster_failure``
    disturbance's per-vehicle table. Leading batch axes (one vehicle per row) broadcast.
    """

    table: jax.Array
    B: jax.Array
    onset: jax.Array
    factor: jax.Array

    @classmethod
    def from_set(cls, thrusters: ThrusterSet) -> Thrusters:
        """The arrays of a :class:`~auv_gym.thrusters.ThrusterSet`, all healthy (float64 numpy arrays)."""
        if isinstance(thrusters, Thrusters):
            return thrusters
        if not isinstance(thrusters, ThrusterSet):
            raise ValueError(f"thrusters must be a ThrusterSet or an auv_gym.jax.Thrusters, got {thrusters!r}")
        return _thruster_arrays(thrusters)

    @property
    def n(self) -> int:
        """Number of thrusters."""
        return self.table.shape[-2]

    def failed(self, thruster: int, factor: float = 0.0, onset: float = 0.0) -> Thrusters:
        """A copy in which ``thruster`` keeps ``factor`` of its thrust from ``onset`` (s) on
        (:class:`auv_gym.thrusters.ThrusterFailure`'s meaning)."""
        return self._replace(onset=jnp.asarray(self.onset).at[..., thruster].set(onset),
                             factor=jnp.asarray(self.factor).at[..., thruster].set(factor))  # fmt: skip


@functools.lru_cache(maxsize=16)
def _thruster_arrays(thrusters: ThrusterSet) -> Thrusters:
    n = thrusters.n
    return Thrusters(np.array(thrusters.packed()), np.array(thrusters.B), np.full(n, np.inf), np.ones(n))


def steady_thrust(table, commands):
    """(steady thrust (..., n) in N, saturated (..., n) bool) of commands (..., n) in [-1, 1]:
    :func:`auv_gym.thrusters.steady_thrust_kernel`'s arithmetic (a command of exactly 0 reads the
    reverse curve at s = 0, giving no thrust, as there)."""
    table = jnp.asarray(table)
    d = table[..., T_DEADBAND]
    # s is exactly 1 at |u| = 1 in the kernel ((1 - d) / (1 - d)), where "saturated" compares raw >= limit
    # at a tie; XLA may fold the division into a reciprocal product one rounding off, so pin it there.
    s = jnp.where(jnp.abs(commands) >= 1.0, 1.0, jnp.maximum(jnp.abs(commands) - d, 0.0) / (1.0 - d))
    forward = commands > 0
    a = jnp.where(forward, table[..., T_FWD], table[..., T_REV])
    b = jnp.where(forward, table[..., T_FWD + 1], table[..., T_REV + 1])
    limit = jnp.where(forward, table[..., T_MAX_FWD], table[..., T_MAX_REV])
    raw = (a + b * s) * s
    return jnp.where(forward, 1.0, -1.0) * jnp.minimum(raw, limit), (raw >= limit) & (raw > 0)


def lag_factors(table, dt):
    """exp(-dt / tau) per thruster (0 where tau = 0): the part of the thrust error left after ``dt``
    (:meth:`auv_gym.thrusters.ThrusterSet.lag_factors`)."""
    tau = jnp.asarray(table)[..., T_TAU]
    positive = tau > 0
    return jnp.where(positive, jnp.exp(-dt / jnp.where(positive, tau, 1.0)), 0.0)


def mean_lag_factors(table, dt):
    """(tau / dt)(1 - exp(-dt / tau)) per thruster (0 where tau = 0): the thrust error averaged over a step
    of ``dt``, as a fraction of the error at its start (:meth:`auv_gym.thrusters.ThrusterSet.mean_lag_factors`,
    expm1 as there)."""
    tau = jnp.asarray(table)[..., T_TAU]
    positive = tau > 0
    safe = jnp.where(positive, tau, 1.0)
    return jnp.where(positive, (safe / dt) * -jnp.expm1(-dt / safe), 0.0)


def advance_thrust(thrust, target, factors):
    """The thrust after one step of the first-order lag tau t' = target - t, target held (exact):
    t + (target - t)(1 - f), written target + (t - target) f as the numba kernel writes it."""
    return target + (thrust - target) * factors


def health(t, onset, factor):
    """Thrust multiplier (..., n) at time ``t`` (s): ``factor`` where t >= onset, else 1."""
    return jnp.where(jnp.asarray(t)[..., None] >= onset, factor, 1.0)


def wrench(B, thrust):
    """Body wrench (..., 6) = B t (force, torque about C_G) of thrusts (..., n)."""
    return jnp.einsum("...kj,...j->...k", jnp.asarray(B), thrust)


class ThrusterOutput(NamedTuple):
    """One control step of the thrusters: ``thrust`` (..., n), the lag's new state (before failure);
    ``delivered`` (..., n), health times the step's mean thrust (N); ``saturated`` (..., n) bool; ``force`` and
    ``torque`` (..., 3), the body wrench applied over the interval (the attitude-only plant: no force)."""

    thrust: jax.Array
    delivered: jax.Array
    saturated: jax.Array
    force: jax.Array
    torque: jax.Array


def thruster_wrench(thrust, commands, control_dt, thrusters: Thrusters, t=0.0, attitude_only: bool = False):
    """Steps 1-5 of the module docstring for one control interval of ``control_dt`` starting at time ``t``:
    ``thrust`` (..., n) the lag's state, ``commands`` (..., n) (clipped to [-1, 1] here). Returns a
    :class:`ThrusterOutput`."""
    p = Thrusters.from_set(thrusters)
    u = jnp.clip(commands, -1.0, 1.0)
    target, saturated = steady_thrust(p.table, u)
    delivered = health(t, p.onset, p.factor) * advance_thrust(thrust, target, mean_lag_factors(p.table, control_dt))
    thrust = advance_thrust(thrust, target, lag_factors(p.table, control_dt))
    w = wrench(p.B, delivered)
    force = jnp.zeros_like(w[..., 0:3]) if attitude_only else w[..., 0:3]
    return ThrusterOutput(thrust, delivered, saturated, force, w[..., 3:6])


def step_thrusters(x, thrust, commands, dt, thrusters, integrator: str = DEFAULT_INTEGRATOR, params=ODIN,
                   current=None, attitude_only: bool | None = None, n_steps: int = 1, t=0.0,
                   control_dt=None):  # fmt: skip
    """One control interval of ``n_steps`` physics steps of ``dt`` under thruster ``commands``: what the
    Gymnasium envs do in ``action_mode="thrusters"`` (the lag advanced once over the interval
    n_steps * dt, its mean thrust held over it), as a pure JAX function.

    Args:
        x (jax.Array): packed states (..., 18).
        thrust (jax.Array): the thrusters' lag state (..., n), N (zero at an episode's start).
        commands (jax.Array): thruster commands (..., n), clipped to [-1, 1].
        dt (float): the physics step (s), as :func:`auv_gym.jax.step`'s.
        thrusters (ThrusterSet | Thrusters): the vehicle's thrusters (a :class:`Thrusters` pytree is
            traced and differentiable).
        integrator (str): as :func:`auv_gym.jax.step`'s.
        params (VehicleParams | Vehicle): as :func:`auv_gym.jax.step`'s.
        current (jax.Array | None): as :func:`auv_gym.jax.step`'s.
        attitude_only (bool | None): as :func:`auv_gym.jax.step`'s (the attitude-only plant applies the torque only).
        n_steps (int): physics steps in the control interval.
        t (float): the interval's start time (s), read by the failure table only.
        control_dt (float | None): the interval the lag advances over (s; default n_steps * dt; the envs
            pass their ``control_dt``, which n_steps * dt may miss by a rounding).

    Returns (new packed states, :class:`ThrusterOutput`).
    """
    if attitude_only is None:
        from ..integrators import get_integrator

        attitude_only = get_integrator(integrator).attitude_only
    interval = n_steps * dt if control_dt is None else control_dt
    out = thruster_wrench(thrust, commands, interval, thrusters, t, attitude_only)
    x = step(x, out.force, out.torque, dt, integrator, params, current, attitude_only, n_steps)
    return x, out
