"""auv-gym: Gymnasium benchmark for geometric tracking control of the ODIN AUV on SE(3).

Physics (no Gymnasium needed)::

    from auv_gym import ODIN, VehicleParams, Simulator
"""

from . import so3
from .envs import register_envs
from .integrators import INTEGRATORS, get_integrator
from .params import ODIN, VehicleParams
from .simulator import Simulator

register_envs()

__version__ = "0.1.0"
__all__ = ["ODIN", "INTEGRATORS", "Simulator", "VehicleParams", "get_integrator", "so3", "__version__"]
