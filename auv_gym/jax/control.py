"""The geometric tracking law of docs/model.md, Section 6, in JAX, and differentiable closed-loop returns.

:func:`geometric_control` is :func:`auv_gym.control.geometric_control_from_errors` written for JAX (the
same formula, term by term); :func:`closed_loop_return` runs a batch of episodes of a functional env
under it and returns their mean return, differentiable with respect to the gains (``auv-gym tune
--method gradient``) or the vehicle parameters.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from ..control import GeometricGains
from .envs import EnvParams, TrackingEnv
from .physics import Vehicle, cross


class Gains(NamedTuple):
    """:class:`auv_gym.control.GeometricGains` as arrays (a pytree): L_nu, L_Omega, N (3, 3), K (3,), phi_slope.
    Built by :meth:`from_gains`; no validation happens here (the law is evaluated for any value, so
    that a gradient step can leave and re-enter the valid set: parameterise to stay in it)."""

    L_nu: jax.Array
    L_Omega: jax.Array
    N: jax.Array
    K: jax.Array
    phi_slope: jax.Array

    @classmethod
    def from_gains(cls, gains: GeometricGains) -> Gains:
        """The arrays of validated :class:`~auv_gym.control.GeometricGains`."""
        return cls(*(jnp.asarray(a) for a in (gains.L_nu, gains.L_Omega, gains.N, gains.K, gains.phi_slope)))


def attitude_potential_gradient(Q, K):
    """S(Q) = sum_i k_i e_i x (Q^T e_i) (:func:`auv_gym.control.attitude_potential_gradient`)."""
    return jnp.stack(
        [K[1] * Q[1, 2] - K[2] * Q[2, 1], K[2] * Q[2, 0] - K[0] * Q[0, 2], K[0] * Q[0, 1] - K[1] * Q[1, 0]]
    )


def geometric_control(err: dict, ref, vehicle: Vehicle, gains: Gains, attitude_only: bool = False):
    """Force and torque (N, Nm) of the geometric law (5.7)-(5.8), or (4.8) with ``attitude_only``.

    ``err``: the tracking errors of :func:`auv_gym.jax.envs.tracking_errors` (x, Q, v, omega, g);
    ``ref``: the packed reference row (24,); ``vehicle``: the nominal model the law is designed on.
    """
    x, Q, v, omega, g = err["x"], err["Q"], err["v"], err["omega"], err["g"]
    nu_r, Omega_r, dnu_r, dOmega_r = ref[12:15], ref[15:18], ref[18:21], ref[21:24]
    M, J, drag = jnp.asarray(vehicle.M), jnp.asarray(vehicle.J), jnp.asarray(vehicle.drag)
    QT = Q.T
    QtOr = QT @ Omega_r
    torque = (-gains.L_Omega @ omega + J @ (QT @ dOmega_r) + cross(QtOr, J @ QtOr)
              + cross(jnp.asarray(vehicle.r_cb), vehicle.buoyancy * g)
              + gains.phi_slope * attitude_potential_gradient(Q, gains.K))  # fmt: skip
    if attitude_only:
        return jnp.zeros_like(torque), torque
    nu_t = nu_r + cross(Omega_r, x)
    Qt_nu_t = QT @ nu_t
    nu, Om = v + Qt_nu_t, omega + QtOr
    torque = torque + cross(Qt_nu_t, M @ Qt_nu_t) - drag[3:6] * jnp.abs(Om) * Om
    dnu_t = dnu_r + cross(dOmega_r, x) + cross(Omega_r, Q @ v)
    force = (-gains.L_nu @ v + M @ (QT @ dnu_t) + cross(QtOr, M @ nu) - drag[0:3] * jnp.abs(nu) * nu
             - (vehicle.weight - vehicle.buoyancy) * g - QT @ (gains.N @ x))  # fmt: skip
    return force, torque


def geometric_action(env: TrackingEnv, state, gains: Gains, vehicle: Vehicle | None = None):
    """The law's normalised, saturated action at ``state`` (the baseline ``GeometricController``'s,
    computed from the float64 errors instead of the float32 observation). ``vehicle``: the nominal
    model (default: the mission's)."""
    if env.action_mode != "direct":
        raise ValueError(f"env: the geometric law acts with a wrench; make the env with action_mode='direct', "
                         f"not {env.action_mode!r}")  # fmt: skip
    vehicle = Vehicle.from_params(env.mission.params) if vehicle is None else vehicle
    _, ref, err = env._evaluate(state)
    force, torque = geometric_control(err, ref, vehicle, gains, env.attitude_only)
    u = torque if env.attitude_only else jnp.concatenate([force, torque])
    return jnp.clip(u / env.action_scale, -1.0, 1.0)


def episode_return(env: TrackingEnv, params: EnvParams, gains: Gains, key, steps: int | None = None):
    """The return of one episode under the geometric law from random initial errors drawn with ``key``,
    over ``steps`` control steps (default the env's episode). After a termination the state is frozen
    and rewards stop, so the return is the Gymnasium episode's and stays finite."""
    _, state = env.reset_env(key, params)
    steps = env.max_episode_steps if steps is None else int(steps)

    @jax.checkpoint  # reverse mode keeps one state per control step, recomputing the substeps' internals
    def body(carry, _):
        state, alive, total = carry
        action = geometric_action(env, state, gains)
        _, new, reward, done, _ = env.step_env(None, state, action, params)
        total = total + jnp.where(alive, reward, 0.0)
        state = jax.tree_util.tree_map(lambda a, b: jnp.where(alive, a, b), new, state)
        return (state, alive & ~done, total), None

    (_, _, total), _ = jax.lax.scan(body, (state, jnp.asarray(True), jnp.asarray(0.0)), None, length=steps)
    return total


def closed_loop_return(env: TrackingEnv, params: EnvParams, gains: Gains, keys, steps: int | None = None):
    """The mean :func:`episode_return` over the initial errors drawn with ``keys`` (B, 2), vmapped."""
    return jnp.mean(jax.vmap(lambda k: episode_return(env, params, gains, k, steps))(keys))
