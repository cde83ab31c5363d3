"""Baseline controllers for auv-gym: the thesis' geometric tracking law, open loop, and run helpers."""

from .geometric import THESIS_GAINS, GeometricGains, attitude_error, geometric_control, lyapunov
from .rollout import Rollout, feedback_law, initial_state, open_loop_law, run_mission

__all__ = [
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
