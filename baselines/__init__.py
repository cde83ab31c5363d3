"""Baseline controllers for auv-gym: the thesis' geometric tracking law, open loop, and run helpers."""

from .geometric import THESIS_GAINS, GeometricGains, attitude_error, geometric_control, lyapunov
from .policies import GeometricController, ObservationPolicy, OpenLoopController, env_core
from .rollout import Rollout, feedback_law, initial_state, open_loop_law, run_mission

__all__ = [
    "GeometricController",
    "ObservationPolicy",
    "OpenLoopController",
    "env_core",
    "THESIS_GAINS",
    "GeometricGains",
    "Rollout",
    "attitude_error",
    "feedback_law",
    "geometric_control",
    "initial_state",
    "lyapunov",
    "open_loop_law",
    "run_mission",
]
