"""auv_gym.jax: the differentiable twin of auv-gym's physics and envs, in JAX (optional: ``pip install auv-gym[jax]``).

The numba kernels stay the engine of the Gymnasium envs; this package is the same model written for
XLA, fed by the same parameter and integrator tables, so that it can be ``jit``-ed, ``vmap``-ed and
differentiated (docs/jax.md). Nothing in :mod:`auv_gym` imports it.

Use float64 (``jax.config.update("jax_enable_x64", True)``) to match the numba kernels to round-off;
in JAX's default float32 the same code runs at float32's precision.
"""

from .envs import DrawnReference, EnvParams, EnvState, TrackEnv, TrackingEnv, make
from .physics import Vehicle, accelerations, so3_exp, step
from .thrusters import Thrusters, step_thrusters, thruster_wrench

__all__ = ["DrawnReference", "EnvParams", "EnvState", "TrackEnv", "TrackingEnv", "Thrusters", "Vehicle",
           "accelerations", "make", "so3_exp", "step", "step_thrusters", "thruster_wrench"]  # fmt: skip
