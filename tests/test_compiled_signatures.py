"""The kernels see one numba type per argument, whichever way its array was made.

numba compiles one specialisation per argument type, and an array's writeable flag is part of its
type: a read-only and a writable table of the same shape are two compiles of the kernel (10-35 s each
for the physics kernels, measured on the 2-core development machine). These tests pin the flag of each argument that
used to arrive both ways, without compiling anything: they compare ``numba.typeof`` of the arguments.
"""

import copy
import pickle

import gymnasium as gym
import numba
import numpy as np

from auv_gym import ODIN, Simulator, sensors
from auv_gym.sensors import Sensors, SensorSuite


def types(args) -> list:
    return [numba.typeof(a) for a in args]


def test_one_vehicle_and_many_give_the_kernel_the_same_params_type():
    """One VehicleParams (its packed row is read-only) and a list of them (stacked: writable) used to be
    two specialisations of every physics kernel; the simulator now keeps a writable copy of either."""
    shared, per_vehicle = Simulator(ODIN, num_envs=3), Simulator([ODIN, ODIN, ODIN], num_envs=3)
    assert numba.typeof(shared.kernel_parts()[3]) == numba.typeof(per_vehicle.kernel_parts()[3])
    assert numba.typeof(shared._params_block()) == numba.typeof(Simulator(ODIN)._params_block())


def test_a_copied_env_gives_its_fused_step_the_types_of_the_original():
    """pickle and deepcopy make writable copies of read-only arrays (the integrator's table among the
    simulator's kernel arguments); the copy's are read-only again, so a copied env runs the step its
    original compiled."""
    env = gym.make("AUVHeave-v0").unwrapped
    original = env.core._fused
    for copied in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        fused = copied.core._fused
        assert fused[0] is original[0]  # the same compiled step (functools.cache on its kernels)
        assert types(fused[1]) == types(original[1]) and types(fused[2]) == types(original[2])
        assert types(copied.core.sim.kernel_parts()[1:]) == types(env.core.sim.kernel_parts()[1:])


def test_sensors_read_the_state_as_the_envs_pass_it(monkeypatch):
    """A user's writable state is read through a read-only view, as the envs' states are."""
    suite = SensorSuite(Sensors(), num_envs=2, clock_dt=0.01)
    states = Simulator(num_envs=2).state_array
    seen = []
    monkeypatch.setattr(sensors, "_sample", lambda *args: seen.append(numba.typeof(args[5])))
    suite.sample(0.0, np.array(states))
    suite.sample(0.0, states)
    assert not states.flags.writeable and seen[0] == seen[1] == numba.typeof(states)
