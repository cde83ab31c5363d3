"""Baseline policies with the stable-baselines3 ``predict`` API, acting on the env's observation alone.

- :class:`GeometricController`: the thesis' almost-global geometric law (the reference baseline);
- :class:`GeometricIntegralController`: the thesis' law plus integral action with anti-windup;
- :class:`PIDController`: a body-frame PID, what a user would try first;
- :class:`OpenLoopController`: feed-forward inverse dynamics along the reference;
- :class:`NMPCController`: nonlinear MPC on the nominal model (CasADi, real-time iteration, the ``nmpc`` extra;
  docs/nmpc.md), with :class:`NMPCSettings`;
- :class:`ThrusterAllocation`: any of these on thrusters (``action_mode="thrusters"``), through the allocator;
- :class:`~baselines.policies.rl.TrainedPolicy`: a trained stable-baselines3 agent (``rl`` extra), loaded
  with its normalisation and env options by :func:`~baselines.policies.rl.load_agent`.
"""

from .allocated import ThrusterAllocation
from .base import ObservationPolicy, env_core
from .geometric import GeometricController
from .geometric_integral import GeometricIntegralController, GeometricIntegralGains
from .nmpc import NMPCController, NMPCSettings
from .open_loop import OpenLoopController
from .pid import PIDController, PIDGains

__all__ = [
    "GeometricController",
    "GeometricIntegralController",
    "GeometricIntegralGains",
    "NMPCController",
    "NMPCSettings",
    "ObservationPolicy",
    "OpenLoopController",
    "PIDController",
    "PIDGains",
    "ThrusterAllocation",
    "env_core",
]
