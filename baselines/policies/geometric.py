"""The geometric tracking law (defined in :mod:`auv_gym.control`, where the envs' residual mode uses it)."""

from auv_gym.control import (  # noqa: F401
    THESIS_GAINS,
    GeometricGains,
    attitude_error,
    attitude_potential_gradient,
    geometric_control,
    geometric_control_from_errors,
    lyapunov,
)
