"""The Simulator: batching, inputs as functions of time and state, and rejection of bad input."""

import numpy as np
import pytest

from auv_gym import ODIN, Simulator, VehicleParams, so3


def random_states(n, seed=0):
    rng = np.random.default_rng(seed)
    return (
        rng.normal(size=(n, 3)),
        so3.exp(rng.normal(size=(n, 3))),
        0.3 * rng.normal(size=(n, 3)),
        0.3 * rng.normal(size=(n, 3)),
        30 * rng.normal(size=(n, 3)),
        5 * rng.normal(size=(n, 3)),
    )


@pytest.mark.parametrize("name", ["rkcg4", "cg3", "cg4", "rk4", "lgvi"])
@pytest.mark.parametrize("n", [5, 300])  # SIMD blocks: one partial; many and a partial one
def test_batch_equals_single_runs(name, n):
    """Each vehicle of a batch follows exactly the path it follows alone (1e-14: the same arithmetic,
    only the loop order differs)."""
    attitude_only = name == "lgvi"
    b, R, nu, Om, f, tq = random_states(n)
    if attitude_only:
        nu[:] = 0
    batch = Simulator(ODIN, integrator=name, dt=0.01, num_envs=n, attitude_only=attitude_only)
    batch.reset(b, R, nu, Om)
    batch.step(f, tq, n_steps=50)
    for i in range(0, n, max(1, n // 7)):
        one = Simulator(ODIN, integrator=name, dt=0.01, num_envs=1, attitude_only=attitude_only)
        one.reset(b[i : i + 1], R[i : i + 1], nu[i : i + 1], Om[i : i + 1])
        one.step(f[i : i + 1], tq[i : i + 1], n_steps=50)
        assert np.allclose(one.get_state()[0], batch.get_state()[i], rtol=0, atol=1e-14)


def test_per_vehicle_params():
    heavy = ODIN.replace(mass=200.0, weight=200 * 9.81)
    sim = Simulator([ODIN, heavy], num_envs=2)
    sim.step(np.zeros(3), np.zeros(3), n_steps=100)
    # ODIN is 1.3 N buoyant: rises (b3 < 0); the heavy one sinks.
    assert sim.b[0, 2] < 0 < sim.b[1, 2]
    single = Simulator(heavy)
    single.step(np.zeros(3), np.zeros(3), n_steps=100)
    assert np.allclose(single.b[0], sim.b[1], atol=1e-15)


@pytest.mark.parametrize("name", ["rkcg4", "cg3", "cg4", "rk4", "lgvi", "lgvi-thesis"])
def test_constant_control_function_equals_held_input(name):
    """A control function returning constants gives the held-input result (1e-14: the stage path
    and the fused kernel share their per-stage functions)."""
    attitude_only = name.startswith("lgvi")
    b, R, nu, Om, f, tq = random_states(3, seed=2)
    if attitude_only:
        nu[:] = 0
    sims = [Simulator(ODIN, integrator=name, dt=0.02, num_envs=3, attitude_only=attitude_only) for _ in range(2)]
    for sim in sims:
        sim.reset(b, R, nu, Om)
    sims[0].step(f, tq, n_steps=20)
    sims[1].step_control(lambda t, b, R, nu, Om: (f, tq), n_steps=20)
    assert np.allclose(sims[0].get_state(), sims[1].get_state(), rtol=0, atol=1e-14)
    assert sims[0].t == pytest.approx(sims[1].t) == pytest.approx(0.4)


def test_control_function_sees_stage_times():
    sim = Simulator(ODIN, integrator="rkcg4", dt=0.1)
    seen = []

    def control(t, b, R, nu, Om):
        seen.append(t)
        return np.zeros(3), np.zeros(3)

    sim.step_control(control, n_steps=2)
    assert np.allclose(seen, [0, 0.05, 0.05, 0.1, 0.1, 0.15, 0.15, 0.2])


def test_time_dependent_force_matches_closed_form():
    """A time-varying surge force on a drag-free vehicle: nu(t) is the integral of F(t)/M, exact to
    the method's truncation error (1e-10 at h = 0.01 over 2 s for order 4)."""
    body = ODIN.replace(drag=(0,) * 6, buoyancy=ODIN.weight)
    sim = Simulator(body, dt=0.01)
    sim.step_control(lambda t, *_: (np.array([[np.sin(t), 0, 0]]), np.zeros(3)), n_steps=200)
    expected = (1 - np.cos(2.0)) / body.M[0, 0]
    assert abs(sim.nu[0, 0] - expected) < 1e-10


# --------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("mass", 0.0, "mass"),
        ("mass", -1.0, "mass"),
        ("weight", np.nan, "weight"),
        ("buoyancy", -5.0, "buoyancy"),
        ("inertia", (1.0, -1.0, 1.0), "inertia"),
        ("inertia", np.zeros((3, 3)), "inertia"),
        ("inertia", [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], "symmetric"),
        ("added_mass", (1.0, -1.0, 1.0), "added_mass"),
        ("added_inertia", (0, 0, -1), "added_inertia"),
        ("drag", (-1, -1, -1, -1, -1, 2.0), "drag"),
        ("drag", (-1, -1), "drag"),
        ("r_cb", (0, 0), "r_cb"),
        ("r_cb", (0, 0, np.inf), "r_cb"),
    ],
)
def test_invalid_params_name_the_field(field, value, message):
    with pytest.raises(ValueError, match=message):
        ODIN.replace(**{field: value})


def test_full_matrix_params_accepted():
    p = ODIN.replace(inertia=[[5.0, 0.1, 0], [0.1, 5.0, 0], [0, 0, 6.0]])
    assert p.J[0, 1] == 0.1
    assert p == ODIN.replace(inertia=[[5.0, 0.1, 0], [0.1, 5.0, 0], [0, 0, 6.0]])


@pytest.mark.parametrize(
    "kwargs, message",
    [
        ({"integrator": "euler"}, "unknown integrator 'euler'"),
        ({"dt": 0.0}, "dt"),
        ({"dt": -0.01}, "dt"),
        ({"dt": np.nan}, "dt"),
        ({"num_envs": 0}, "num_envs"),
        ({"num_envs": 2.5}, "num_envs"),
        ({"integrator": "lgvi"}, "attitude-only"),
        ({"params": "ODIN"}, "params"),
    ],
)
def test_invalid_simulator_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Simulator(**kwargs)


@pytest.mark.parametrize(
    "force, torque, message",
    [
        (np.zeros((2, 3)), np.zeros((2, 3)), r"force must have shape \(4, 3\)"),
        (np.zeros((4, 2)), np.zeros((4, 3)), "force must have shape"),
        (np.zeros((4, 3)), np.zeros((1, 3)), "torque must have shape"),
        (np.full((4, 3), np.nan), np.zeros((4, 3)), "force must be finite"),
        (np.zeros((4, 3)), np.array([[0, 0, np.inf]] * 4), "torque must be finite"),
        ("a", np.zeros(3), "force must hold real numbers"),
    ],
)
def test_bad_inputs_raise_and_leave_state_unchanged(force, torque, message):
    sim = Simulator(num_envs=4)
    before = sim.get_state()
    with pytest.raises(ValueError, match=message):
        sim.step(force, torque)
    assert np.array_equal(sim.get_state(), before)
    assert sim.t == 0.0


def test_bad_reset_and_steps():
    sim = Simulator(num_envs=2)
    with pytest.raises(ValueError, match="R must be rotation matrices"):
        sim.reset(R=np.ones((2, 3, 3)))
    with pytest.raises(ValueError, match="R must be rotation matrices"):
        sim.reset(R=-np.eye(3))
    with pytest.raises(ValueError, match="b must have shape"):
        sim.reset(b=np.zeros((3, 3)))
    with pytest.raises(ValueError, match="Omega must be finite"):
        sim.reset(Omega=[np.nan, 0, 0])
    with pytest.raises(ValueError, match="n_steps"):
        sim.step(np.zeros(3), np.zeros(3), n_steps=0)
    with pytest.raises(ValueError, match="control must be callable"):
        sim.step_control("not a function")
    with pytest.raises(ValueError, match="force returned by control must be finite"):
        sim.step_control(lambda *a: (np.full(3, np.nan), np.zeros(3)))
    att = Simulator(integrator="lgvi", attitude_only=True)
    with pytest.raises(ValueError, match="nu must be zero"):
        att.reset(nu=[1.0, 0, 0])


def test_vehicle_params_type():
    assert isinstance(ODIN, VehicleParams)
    assert np.allclose(ODIN.M, np.diag([193.8] * 3))
    assert ODIN.buoyancy - ODIN.weight == pytest.approx(1.3)
