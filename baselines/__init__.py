"""Baselines for auv-gym: the policies (:mod:`baselines.policies`), the harness that evaluates, compares,
tunes and trains them (:mod:`baselines.harness`), the studies behind the published results
(:mod:`baselines.studies`), and the ``auv-gym`` command line (:mod:`baselines.cli`).

The names most users need are importable from here::

    from baselines import GeometricController, PIDController, OpenLoopController
    from baselines import load_agent  # a trained agent with its normalisation and env options (rl extra)
"""

from auv_gym.control import THESIS_GAINS, GeometricGains, attitude_error, geometric_control, lyapunov

from .harness.rollout import Rollout, feedback_law, initial_state, open_loop_law, run_mission
from .policies import (
    GeometricController,
    GeometricIntegralController,
    GeometricIntegralGains,
    ObservationPolicy,
    OpenLoopController,
    PIDController,
    PIDGains,
    env_core,
)
from .policies.rl import TrainedPolicy, load_agent

__all__ = [
    "THESIS_GAINS",
    "GeometricController",
    "GeometricGains",
    "GeometricIntegralController",
    "GeometricIntegralGains",
    "ObservationPolicy",
    "OpenLoopController",
    "PIDController",
    "PIDGains",
    "Rollout",
    "TrainedPolicy",
    "attitude_error",
    "env_core",
    "feedback_law",
    "geometric_control",
    "initial_state",
    "load_agent",
    "lyapunov",
    "open_loop_law",
    "run_mission",
]
