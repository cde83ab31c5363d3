"""Thrusters wired into the envs: linear damping, ``action_mode="thrusters"``, the ``vehicle`` option and the
BlueROV2 ids, the allocator wrapper, the thruster-failure disturbance (docs/thrusters.md, Sections 7-9)."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import auv_gym  # noqa: F401  (registers the ids)
from auv_gym import dynamics as dyn
from auv_gym.disturbances import Current, Disturbances, ThrusterFault, resolve, scaled
from auv_gym.envs.core import TrackingCore
from auv_gym.envs.registry import ENV_IDS, ENVS, make_core
from auv_gym.integrators import get_integrator
from auv_gym.params import BLUEROV2_HEAVY, BLUEROV2_HEAVY_LINEAR_DAMPING, ODIN, P_SIZE, VehicleParams
from auv_gym.simulator import Simulator
from auv_gym.thrusters import (
    BLUEROV2_HEAVY_THRUSTERS,
    ODIN_THRUSTERS,
    ThrusterSet,
    allocator_axis_capacity,
    steady_thrust,
)
from auv_gym.vehicles import ODIN_WRENCH_LIMITS, Vehicle, get_vehicle
from baselines.harness.specs import resolve as resolve_spec
from baselines.policies import GeometricController, ThrusterAllocation

# --------------------------------------------------------------------------- linear damping


def test_linear_drag_field_packed_and_checked():
    assert BLUEROV2_HEAVY.linear_drag == tuple(-d for d in BLUEROV2_HEAVY_LINEAR_DAMPING)
    assert ODIN.linear_drag == (0.0,) * 6 and ODIN.packed().size == P_SIZE
    assert np.array_equal(BLUEROV2_HEAVY.L_nu, [-13.7, 0.0, -33.0])
    assert np.array_equal(BLUEROV2_HEAVY.L_Omega, [0.0, -0.8, 0.0])
    with pytest.raises(ValueError, match="linear_drag"):
        ODIN.replace(linear_drag=(1.0, 0, 0, 0, 0, 0))
    with pytest.raises(ValueError, match="linear_drag"):
        ODIN.replace(linear_drag=(0.0,) * 5)


def test_linear_drag_in_the_accelerations():
    """The vector field at a state with surge speed u and pitch rate q, by hand: M_11 u' = D_1 u|u| + L_1 u
    + phi_1 and J_22 q' = D_5 q|q| + L_5 q (no Coriolis for one axis each, buoyancy trimmed, r_CB along
    b3 so no righting moment at R = I); to 1e-14 relative (a few roundings)."""
    p = BLUEROV2_HEAVY.replace(buoyancy=BLUEROV2_HEAVY.weight)
    u, q, phi = 0.4, 0.3, 20.0
    X = np.zeros((18, 1))
    X[3:12, 0] = np.eye(3).ravel()
    X[12, 0], X[16, 0] = u, q
    U = np.zeros((9, 1))
    U[0, 0] = phi
    method = get_integrator("rkcg4")
    K = np.zeros((method.stages, dyn.RATES_SIZE, 1))
    assert dyn.cf_stage_rates(0, X, U, np.ascontiguousarray(p.packed()[:, None]), False, True, K)
    expected_u = (-141.0 * u * u - 13.7 * u + phi) / p.M[0, 0]
    expected_q = (-0.47 * q * q - 0.8 * q) / p.J[1, 1]
    assert K[0, 3, 0] == pytest.approx(expected_u, rel=1e-14)
    assert K[0, 7, 0] == pytest.approx(expected_q, rel=1e-14)


def test_linear_drag_terminal_speed():
    """A constant surge force F balances 141 u^2 + 13.7 u = F: the terminal speed after 20 s (the speed's
    time constant is about 0.1 s) is the root to 1e-12 (an RK method's fixed point is the ODE's)."""
    p = BLUEROV2_HEAVY.replace(buoyancy=BLUEROV2_HEAVY.weight)
    sim = Simulator(p, dt=0.01)
    sim.reset()
    F = 50.0
    sim.step(np.array([[F, 0.0, 0.0]]), np.zeros((1, 3)), n_steps=2000)
    root = (-13.7 + math.sqrt(13.7**2 + 4 * 141.0 * F)) / (2 * 141.0)
    assert sim.nu[0, 0] == pytest.approx(root, rel=1e-12)
    assert abs(sim.nu[0, 1]) < 1e-12 and abs(sim.nu[0, 2]) < 1e-12


# --------------------------------------------------------------------------- thruster mode


def test_thruster_mode_spaces_lag_and_info():
    """ODIN's linear thrusters: a held command u's steady thrust T = u * 53.03 N is approached through the
    exact lag; what control step k delivers is the lag's mean over it, T (1 - m f^(k-1)) with
    f = exp(-dt / tau) and m = (tau / dt)(1 - f) (to 1e-12 N); the wrench is B t; the info reports thrust and
    saturation."""
    core = TrackingCore("heave", num_envs=2, action_mode="thrusters")
    assert core.action_dim == 8 and core.thrusters is not None
    core.reset_vehicles(np.arange(2), initial_error="thesis")
    u = np.array([[0.5, -0.2, 0.0, 0.1, 1.0, -1.0, 0.3, 0.0]] * 2)
    target = steady_thrust(ODIN_THRUSTERS, u)
    for k in range(1, 4):
        core.step(u)
        f = math.exp(-0.05 / 0.1)
        expected = target * (1.0 - (0.1 / 0.05) * (1.0 - f) * f ** (k - 1))
        assert np.abs(core.thrusters.delivered - expected).max() < 1e-12
    wrench = np.concatenate([core.force, core.torque], axis=1)
    assert np.abs(wrench - core.thrusters.delivered @ ODIN_THRUSTERS.B.T).max() < 1e-12
    assert core.thrusters.saturated[0].tolist() == [False] * 4 + [True, True, False, False]
    info = core.info(0)
    assert np.array_equal(info["thrust"], core.thrusters.delivered[0]) and info["saturated"].dtype == bool
    columns = core.info_columns()
    assert columns["thrust"].shape == (2, 8) and columns["saturated"].shape == (2, 8)
    assert core.info_rows(np.array([1]))[0]["thrust"].shape == (8,)
    core.reset_vehicles(np.array([0]))
    assert not core.thrusters.thrust[0].any() and core.thrusters.thrust[1].any()
    with pytest.raises(ValueError, match="finite"):
        core.step(np.full((2, 8), np.nan))


def test_thruster_mode_deadband_and_default_unchanged():
    """The T200's deadband gives no thrust below 0.075; the default env keeps its 6-D wrench action."""
    core = make_core("BlueROV2Heave-v0", num_envs=1)
    core.reset_one(0)
    core.step(np.full((1, 8), 0.07))
    assert not core.thrusters.delivered.any() and not core.force.any() and not core.torque.any()
    plain = TrackingCore("heave")
    assert plain.thrusters is None and plain.action_dim == 6
    assert np.array_equal(plain.action_scale, [150.0, 150.0, 150.0, 60.0, 60.0, 60.0])
    assert "thrust" not in plain.info(0)


def _square_vehicle() -> Vehicle:
    """Six thrusters whose allocation matrix is square and invertible: one along each body axis at the
    C_G (forces), three pairs' worth of torque from offset thrusters; linear curves, no deadband, no lag,
    limits far above what the controller asks for (no saturation)."""
    positions = [(0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0.3, 0), (0, 0, 0.3), (0.3, 0, 0)]
    directions = [(1, 0, 0), (0, 1, 0), (0, 0, 1), (0, 0, 1), (1, 0, 0), (0, 1, 0)]
    square = ThrusterSet(positions, directions, forward_curve=(2000.0, 0.0), reverse_curve=(2000.0, 0.0))
    assert abs(np.linalg.det(square.B)) > 1e-3
    return Vehicle("square", ODIN, square, ODIN_WRENCH_LIMITS, uses_mission_params=True)


@pytest.mark.parametrize("mission", ["heave", "attitude"])
def test_allocator_on_square_thrusters_equals_wrench_mode(mission):
    """Thruster mode under the allocator equals wrench mode to round-off (square invertible B, no
    saturation, lag or deadband): along 60 control steps of the geometric law from the thesis' initial
    errors, each step taken by both from the same state delivers the same wrench to 1e-13 of its largest
    component (B^+ then B: a few roundings) and the same next state to 1e-13. (Run closed loop apart, the
    two drift by 1e-9 to 4e-8 in 3 s: the loop amplifies round-off, the attitude mission's most.)"""
    vehicle = _square_vehicle()
    direct = TrackingCore(mission, vehicle=vehicle)
    thrust = TrackingCore(mission, vehicle=vehicle, action_mode="thrusters")
    law = GeometricController.for_env(direct)
    allocated = ThrusterAllocation(GeometricController.for_env(thrust), vehicle.thrusters)
    for core in (direct, thrust):
        core.reset_one(0, initial_error="thesis")
    for _ in range(60):
        thrust.sim.set_state(direct.sim.get_state())
        thrust.observe()
        assert np.array_equal(thrust.obs, direct.obs)
        direct.step(law.predict(direct.obs)[0])
        thrust.step(allocated.predict(thrust.obs)[0])
        assert not thrust.thrusters.saturated.any()
        assert np.abs(thrust.control - direct.control).max() <= 1e-13 * np.abs(direct.control).max()
        assert np.abs(thrust.sim.state_array - direct.sim.state_array).max() <= 1e-13


def test_residual_thrusters_is_the_residual_through_the_allocator():
    """``action_mode="residual-thrusters"``: the residual's wrench (law plus residual) through the allocator
    to the thrusters. With the square thrusters it delivers residual mode's wrench to 1e-13 (each step from
    the same state); on ODIN the action stays the 6-D wrench and the info reports the thrusters."""
    vehicle = _square_vehicle()
    residual = TrackingCore("heave", vehicle=vehicle, action_mode="residual")
    through = TrackingCore("heave", vehicle=vehicle, action_mode="residual-thrusters")
    for core in (residual, through):
        core.reset_one(0, initial_error="thesis")
    a = np.array([[0.3, -0.2, 0.1, 0.05, -0.1, 0.2]])
    for _ in range(10):
        through.sim.set_state(residual.sim.get_state())
        through.observe()
        residual.step(a)
        through.step(a)
        assert np.abs(through.control - residual.control).max() <= 1e-13 * np.abs(residual.control).max()
    odin = TrackingCore("survey", num_envs=2, action_mode="residual-thrusters")
    assert odin.action_dim == 6 and odin.residual_gains is not None
    odin.reset_vehicles(np.arange(2))
    odin.step(np.zeros((2, 6)))
    assert odin.info(1)["thrust"].shape == (8,) and np.any(odin.thrusters.delivered != 0)
    with pytest.raises(ValueError, match="finite"):
        odin.step(np.full((2, 6), np.inf))


def test_vector_env_and_sb3_infos_in_thruster_mode():
    env = gym.make_vec("BlueROV2Survey-v0", num_envs=3)
    env.reset(seed=1)
    _, _, _, _, infos = env.step(np.full((3, 8), 0.5, dtype=np.float32))
    assert infos["thrust"].shape == (3, 8) and infos["_thrust"].all() and infos["saturated"].shape == (3, 8)
    assert env.unwrapped.core.vehicle.name == "bluerov2-heavy"
    env.close()
    from auv_gym.envs.sb3 import AUVSB3VecEnv

    venv = AUVSB3VecEnv("BlueROV2Heave-v0", num_envs=2, max_episode_steps=2)
    venv.reset()
    for _ in range(2):
        venv.step_async(np.full((2, 8), 0.2, dtype=np.float32))
        _, _, dones, infos = venv.step_wait()
    assert dones.all() and infos[0]["thrust"].shape == (8,) and infos[1]["saturated"].dtype == bool


# --------------------------------------------------------------------------- the vehicle option and the ids


def test_bluerov2_ids_and_vehicle_option():
    for mission in ("attitude", "heave", "surge", "survey"):
        env_id = f"BlueROV2{mission.capitalize()}-v0"
        assert env_id in gym.registry and ENVS[env_id].mission == mission
        assert ENV_IDS[mission].startswith("AUV")  # the mission's default id stays ODIN's
    env = gym.make("BlueROV2Survey-v0")
    core = env.unwrapped.core
    assert core.mission.params == BLUEROV2_HEAVY and core.action_mode == "thrusters" and core.action_dim == 8
    assert env.action_space.shape == (8,)
    reach = allocator_axis_capacity(BLUEROV2_HEAVY_THRUSTERS)
    wrench = TrackingCore("survey", vehicle="bluerov2-heavy")
    assert np.array_equal(wrench.action_scale, np.minimum(-reach[:, 0], reach[:, 1]))
    assert wrench.action_scale[2] == pytest.approx(4 * 39.908)  # heave down: four reverse T200s
    assert gym.make("BlueROV2Heave-v0", action_mode="direct").action_space.shape == (6,)
    with pytest.raises(ValueError, match="vehicle"):
        TrackingCore("heave", vehicle="nautilus")
    assert get_vehicle("odin").params == ODIN and make_core("heave").mission.params == ODIN


def test_missions_fit_the_bluerov2():
    """Why the missions are not rescaled for the BlueROV2 (docs/thrusters.md, Section 8): every
    reference's peak body speed per axis is below the speed at which the vehicle's drag takes 60 % of its
    allocator's reach on that axis."""
    lower = TrackingCore("survey", vehicle="bluerov2-heavy").action_scale
    for mission in ("heave", "surge", "survey"):
        core = TrackingCore(mission, vehicle="bluerov2-heavy")
        t = np.linspace(0.0, core.duration, 2000)
        peak = np.abs(core.reference_rows(t)[:, 12:15]).max(axis=0)
        drag = -(np.array(BLUEROV2_HEAVY.drag[:3]) * peak**2 + np.array(BLUEROV2_HEAVY.linear_drag[:3]) * peak)
        assert np.all(drag <= 0.6 * lower[:3]), (mission, peak, drag)


# --------------------------------------------------------------------------- the allocator policy specs


def test_alloc_specs():
    spec = resolve_spec("geometric+alloc", "AUVHeave-v0")
    assert isinstance(spec.policies[0], ThrusterAllocation) and spec.options == {"action_mode": "thrusters"}
    plain = resolve_spec("pid", "BlueROV2Heave-v0")
    assert isinstance(plain.policies[0], ThrusterAllocation)
    assert plain.policies[0].thrusters == BLUEROV2_HEAVY_THRUSTERS
    direct = resolve_spec("geometric", "BlueROV2Heave-v0", options={"action_mode": "direct"})
    assert isinstance(direct.policies[0], GeometricController)
    assert direct.policies[0].params == BLUEROV2_HEAVY  # the model of the vehicle flown
    other = resolve_spec("geometric", "AUVHeave-v0", options={"vehicle": "bluerov2-heavy", "disturbances": "ocean"})
    assert other.policies[0].params == BLUEROV2_HEAVY and other.options == {}
    core = make_core("BlueROV2Heave-v0", num_envs=2)
    core.reset_vehicles(np.arange(2))
    commands, _ = plain.policies[0].predict(core.obs)
    assert commands.shape == (2, 8) and commands.dtype == np.float64 and np.all(np.abs(commands) <= 1)


# --------------------------------------------------------------------------- thruster failure


FAULT = ThrusterFault(thruster=2, loss=1.0, onset_min=0.5, onset_max=0.5)


def test_named_thruster_fails_at_its_onset():
    core = TrackingCore("heave", action_mode="thrusters", disturbances=Disturbances(thruster_failure=FAULT))
    core.reset_one(0)
    assert core.reset_reports[0]["thruster_failure"] == {"thruster": 2, "factor": 0.0, "onset": 0.5}
    u = np.full((1, 8), 0.4)
    for k in range(15):
        core.step(u)
        dead = k * 0.05 >= 0.5 - 1e-12  # the step starting at t >= onset
        assert (core.thrusters.delivered[0, 2] == 0.0) == dead
        assert np.all(core.thrusters.delivered[0, [0, 1, 3]] > 0)


def test_random_fault_draws_per_vehicle_and_seed():
    world = Disturbances(thruster_failure=ThrusterFault(loss=0.5, onset_min=1.0, onset_max=3.0))
    core = TrackingCore("survey", num_envs=16, action_mode="thrusters", disturbances=world)
    core.rngs = [np.random.default_rng(s) for s in range(16)]
    core.reset_vehicles(np.arange(16))
    draws = [r["thruster_failure"] for r in core.reset_reports]
    assert len({d["thruster"] for d in draws}) > 3 and all(1.0 <= d["onset"] <= 3.0 for d in draws)
    assert all(d["factor"] == 0.5 for d in draws)
    again = TrackingCore("survey", num_envs=1, action_mode="thrusters", disturbances=world)
    again.rngs[0] = np.random.default_rng(5)
    again.reset_one(0)
    assert again.reset_reports[0] == core.reset_reports[5]
    assert again.thrusters.factor[0].tolist().count(0.5) == 1


def test_fault_leaves_the_other_draws_unchanged():
    """The fault's stream is its own: with a current on, turning the fault on changes no current."""
    runs = []
    for fault in (None, FAULT):
        world = Disturbances(Current(), thruster_failure=fault)
        core = TrackingCore("heave", action_mode="thrusters", disturbances=world)
        core.rngs[0] = np.random.default_rng(9)
        core.reset_one(0)
        for _ in range(5):
            core.step(np.zeros((1, 8)))
        runs.append(core.dist.current.copy())
    assert np.array_equal(runs[0], runs[1])


def test_fault_options_and_errors():
    d = resolve({"thruster_failure": ThrusterFault(loss=0.5), "actuators": None})
    assert d.thruster_failure == ThrusterFault(loss=0.5) and d.current is not None
    assert not scaled(Disturbances(thruster_failure=ThrusterFault(loss=0.5)), 0.0).active
    assert scaled(Disturbances(thruster_failure=ThrusterFault(loss=0.5)), 2.0).thruster_failure.loss == 1.0
    with pytest.raises(ValueError, match="severity"):
        scaled(Disturbances(thruster_failure=ThrusterFault(loss=0.8)), 2.0)
    with pytest.raises(ValueError, match="ThrusterFault.loss"):
        ThrusterFault(loss=0.0)
    with pytest.raises(ValueError, match="ThrusterFault.thruster"):
        ThrusterFault(thruster=-1)
    with pytest.raises(ValueError, match="onset_min"):
        ThrusterFault(onset_min=3.0, onset_max=1.0)
    with pytest.raises(ValueError, match="thruster_failure"):
        TrackingCore("heave", disturbances=Disturbances(thruster_failure=FAULT))  # wrench actions
    with pytest.raises(ValueError, match="ThrusterFault.thruster must be < 8"):
        TrackingCore("heave", action_mode="thrusters", disturbances=Disturbances(thruster_failure=ThrusterFault(8)))
    # in thruster mode the thrusters' own lag and limits replace the Actuators part
    ocean = TrackingCore("heave", action_mode="thrusters", disturbances="ocean")
    assert ocean.disturbances.actuators is None and ocean.disturbances.current is not None
    assert isinstance(VehicleParams, type)


def test_the_bluerov2s_residual_base_law_and_its_sweep_record_are_its_own_tuned_gains():
    """Residual modes on the BlueROV2 add to the geometric law with the BlueROV2's tuned gains (ODIN's keep
    ODIN's), and a sweep job records those gains as its input; the NMPC falls back to the same law."""
    from auv_gym.control import load_gains
    from auv_gym.envs.registry import make_core
    from baselines.harness.sweep_spec import job_inputs

    for env_id, vehicle in (("BlueROV2Heave-v0", "bluerov2-heavy"), ("AUVHeave-v0", "odin")):
        core = make_core(env_id, action_mode="residual-thrusters")
        tuned = load_gains(core.mission.gains, "tuned", vehicle)
        assert core.residual_gains.to_dict() == tuned.to_dict()
        config = {"kind": "train", "env": env_id, "mode": "residual-thrusters", "env_options": {}}
        assert job_inputs(config) == {"residual_gains": tuned.to_dict()}
    assert load_gains("heave", "tuned", "bluerov2-heavy").to_dict() != load_gains("heave", "tuned", "odin").to_dict()
