"""The NMPC baseline: its prediction model against the env's physics, the real-time iteration against IPOPT on
the same problem, convergence from the thesis' initial error, hard action bounds, the counted fallback to the
geometric law, determinism, and its spec."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils import seeding

pytest.importorskip("casadi")

from auv_gym.control import load_gains  # noqa: E402
from auv_gym.envs.core import FORCE_LIMIT, TORQUE_LIMIT, TrackingCore  # noqa: E402
from auv_gym.envs.registry import make_core  # noqa: E402
from auv_gym.thrusters import steady_thrust  # noqa: E402
from baselines.harness.evaluation import run_episodes  # noqa: E402
from baselines.harness.specs import evaluate_spec, resolve  # noqa: E402
from baselines.policies import GeometricController, NMPCController, NMPCSettings  # noqa: E402

HEAVE = "AUVHeave-v0"


@pytest.fixture(scope="module")
def heave_nmpc():
    return NMPCController.for_env(make_core(HEAVE))


@pytest.mark.parametrize("vehicle", ["odin", "bluerov2-heavy"])
def test_prediction_model_matches_the_env_physics(heave_nmpc, vehicle):
    """One control interval of the prediction model (RK4 at the env's sim_dt, smoothed drag) against the env's
    own step (rkcg4 at sim_dt) from the thesis' initial error under a held action. Tolerance 1e-6: the two
    fourth-order schemes differ by O(h^5) ~ 1e-10 per substep and the drag smoothing moves the acceleration by
    at most |D| eps^2 / 2 / M ~ 3e-7 m/s^2, i.e. ~2e-8 m/s over 0.05 s; a wrong term (a sign, a frame) moves
    the state by 1e-3 or more. The BlueROV2 Heavy (wrench mode): its own parameters, linear drag included
    (without it the step was 0.07 off; measured 1.8e-7 with it), built by ``for_env`` from the env's vehicle."""
    core = make_core(HEAVE) if vehicle == "odin" else TrackingCore("heave", vehicle=vehicle)
    if vehicle != "odin":
        heave_nmpc = NMPCController.for_env(core)
        assert heave_nmpc.params is core.mission.params and np.any(heave_nmpc.params.L_nu != 0)
        np.testing.assert_array_equal(heave_nmpc.action_scale, core.action_scale)
    core.reset_one(0, "thesis")
    s0 = core.sim.state_array[0].copy()
    action = np.array([0.3, -0.2, 0.5, 0.1, -0.4, 0.2])
    core.step(action[None])
    s1 = core.sim.state_array[0].copy()
    F = heave_nmpc.model.step_function(core.control_dt, 5)
    predicted = np.asarray(F(s0, action)).ravel()
    np.testing.assert_allclose(predicted, s1, rtol=0, atol=1e-6)
    assert np.max(np.abs(predicted - s0)) > 1e-3  # the step moves the state: the comparison is not vacuous


def test_rti_and_ipopt_solve_the_same_problem():
    """At the thesis' initial error IPOPT (the cold start, from the rolled-out guess) converges; from its
    solution one RTI step moves nothing (sqpmethod's KKT test passes at once: the two solvers' problems, bounds
    and multipliers agree), and from the cold guess five reweighted Gauss-Newton SQP steps bring u_0 to IPOPT's.
    Tolerance 0.05 on u_0 (of the range 2): the reweighted Hessian is not the exact one, so the iterates converge
    linearly; measured 0.016 after five steps, while one full step from the cold guess is 0.2 or more away.
    (From the default held guess IPOPT reaches its 100 iterations at this error: the first step falls back.)"""
    core = make_core(HEAVE)
    core.reset_one(0, "thesis")
    heave_nmpc = NMPCController.for_env(core, settings=NMPCSettings(cold_guess="rollout"))
    _, state = heave_nmpc.predict(core.obs.copy())
    assert heave_nmpc.last_info["nmpc_status"] == ["Solve_Succeeded"]  # the cold start: IPOPT, converged
    nw, memory = heave_nmpc._nw, state[0, 1:]
    u0, s0 = memory[heave_nmpc._u_index[0]], memory[heave_nmpc._s_index[0]]
    at_solution = {"x0": memory[:nw], "lam_x0": memory[nw : 2 * nw], "lam_g0": memory[2 * nw :]}
    solution, report = heave_nmpc.solve(s0, 0.0, at_solution)
    assert report["status"] == "Solve_Succeeded" and report["success"]
    np.testing.assert_allclose(solution[:nw], memory[:nw], rtol=0, atol=1e-9)
    five = NMPCController.for_env(core, settings=NMPCSettings(sqp_iterations=5, cold_guess="rollout"))
    fallback_action = five._normalised(*five._fallback_forces(five.parse(core.obs.copy())))[0]
    solution, report = five.solve(s0, 0.0, {"x0": five._cold_start(s0, fallback_action)})
    assert report["success"] and report["iterations"] == 5
    np.testing.assert_allclose(solution[five._u_index[0]], u0, rtol=0, atol=0.05)


@pytest.mark.slow  # 160 RTI steps: ~5 s on this shared machine (load 7); 70 s when every step was IPOPT
def test_converges_on_heave_from_the_thesis_initial_error(heave_nmpc):
    """From the thesis' initial error (60 degrees, 0.14 m) the NMPC ends the 8 s heave mission inside the
    success tolerances (0.05 m, 0.05 rad). From the default held guess the cold IPOPT solves of the first two
    steps reach their 100 iterations and fall back to the geometric law; the third converges (61 iterations)
    and nothing falls back after it (measured), hence at most 2. From the rolled-out guess, nothing falls back."""
    out = run_episodes(heave_nmpc, HEAVE, [0], initial_error="thesis")
    assert out["success"][0] == 1.0
    assert out["final_position_error"][0] < 0.01 and out["final_attitude_error"][0] < 0.01
    assert out["nmpc_fallbacks"][0] <= 2
    assert out["nmpc_solve_time_median"][0] > 0


def test_never_commands_beyond_the_limits(heave_nmpc):
    """From large errors (3 m, 150 degrees, fast spin) the optimum saturates: the problem's hard bounds are the
    action box, the solver's own controls stay inside it (IPOPT may relax bounds by 1e-8 relative, hence the
    1e-6), and the applied wrench never exceeds 150 N / 60 Nm."""
    controls = heave_nmpc._u_index.ravel()
    assert np.all(heave_nmpc._bounds["lbx"][controls] == -1.0) and np.all(heave_nmpc._bounds["ubx"][controls] == 1.0)
    core = make_core(HEAVE)
    Q = np.array([[-0.8, 0.6, 0.0], [-0.6, -0.8, 0.0], [0.0, 0.0, 1.0]])  # 143 degrees about b3
    core.reset_one(0, {"x": (2.0, -2.0, 1.0), "Q": Q, "v": (0.5, 0.0, -0.5), "omega": (1.0, -1.0, 2.0)})
    state, start, saturated = None, np.ones(1, bool), 0
    for _ in range(10):
        action, state = heave_nmpc.predict(core.obs.copy(), state=state, episode_start=start)
        start = np.zeros(1, bool)
        raw = state[0, 1:][controls]  # the solver's controls of this solve
        assert not heave_nmpc.last_info["nmpc_fallback"][0]
        assert np.max(np.abs(raw)) <= 1.0 + 1e-6
        assert np.max(np.abs(action)) <= 1.0
        saturated += int(np.max(np.abs(action)) > 0.999)
        core.step(action.reshape(1, -1))
        assert np.max(np.abs(core.force)) <= FORCE_LIMIT and np.max(np.abs(core.torque)) <= TORQUE_LIMIT
    assert saturated >= 5  # the bounds were active: the test exercised them


def test_a_failed_solve_falls_back_to_the_geometric_law_with_the_flag_set():
    """With one IPOPT iteration allowed no solve converges: every step falls back, the flag is set, the action
    is the tuned geometric law's bit for bit, and the evaluation counts every step as a fallback."""
    core = make_core(HEAVE)
    nmpc = NMPCController.for_env(core, settings=NMPCSettings(max_iter=1))
    geometric = GeometricController.for_env(core, gains=load_gains("heave", "tuned"))
    core.reset_one(0, "thesis")
    action, state = nmpc.predict(core.obs.copy())
    assert nmpc.last_info["nmpc_fallback"].tolist() == [True]
    assert nmpc.last_info["nmpc_status"] == ["Maximum_Iterations_Exceeded"]
    np.testing.assert_array_equal(action, geometric.predict(core.obs.copy())[0])
    assert state[0, 0] == 0.0  # no solution to warm-start from: the next step starts cold
    out = run_episodes(NMPCController.for_env(core, settings=NMPCSettings(max_iter=1, horizon=2)), HEAVE, [0, 1])
    np.testing.assert_array_equal(out["nmpc_fallbacks"], out["steps"])


def _seeded_actions(policy, core, seed: int, steps: int = 6) -> np.ndarray:
    """The policy's actions (steps, n, dim) over ``steps`` control steps of ``core``'s vehicles, vehicle i
    reset from seed + i, the policy's memory reset by episode_start at the first step."""
    for i in range(core.num_envs):
        core.rngs[i], _ = seeding.np_random(seed + i)
        core.reset_one(i)
    state, start, out = None, np.ones(core.num_envs, bool), []
    for _ in range(steps):
        a, state = policy.predict(core.obs.copy(), state=state, episode_start=start)
        start = np.zeros(core.num_envs, bool)
        out.append(a)
        core.step(a)
    return np.array(out)


@pytest.mark.slow  # 24 solves per run, three runs
def test_same_seed_same_actions(heave_nmpc):
    """Two runs of 6 steps from the same seed (fresh cores, the policy's memory reset by episode_start) give
    the same actions to the bit: the NMPC is deterministic (iteration limits, not wall-clock deadlines)."""

    def actions(seed):
        return _seeded_actions(heave_nmpc, TrackingCore("heave", num_envs=2), seed)

    first = actions(7)
    assert first.tobytes() == actions(7).tobytes()
    assert not np.array_equal(first, actions(8))


def test_attitude_mission_and_the_spec():
    """The attitude-only plant (three torques) through the ``nmpc`` spec, with the benchmark's duration option:
    the policy reads the env's duration (its reference clock), converges, and the summary reports the fallback
    fraction."""
    spec = resolve("nmpc", "AUVAttitude-v0", duration=3.0)
    policy = spec.policies[0]
    assert policy.duration == 3.0 and policy.model.nx == 12 and policy.model.nu == 3
    result = evaluate_spec(spec, "AUVAttitude-v0", [1000], extra_options={"duration": 3.0})
    assert result["episodes"]["steps"][0] == 60
    assert result["summary"]["nmpc_fallback_fraction"] == 0.0
    episode = result["episodes"]
    assert episode["final_attitude_error"][0] < episode["rms_attitude_error"][0]  # converging, not drifting


def test_ipopt_remains_an_option():
    """``solver="ipopt"`` solves every step with IPOPT to convergence (warm steps included). The RTI (one SQP
    step per control step from its shifted solution) applies nearly the same actions on heave from the thesis'
    initial error, with the plant driven by IPOPT's. Tolerance 0.1 on the normalised actions: the RTI stops one
    reweighted Gauss-Newton step short of each step's optimum, and the lag carries over; measured at most
    0.058 over the first 8 steps. (On the attitude mission the lag grows to 1.05 in 8 steps: docs/nmpc.md.)
    Both start cold from the rolled-out guess, from which IPOPT converges at this error (from the held one it
    reaches its iteration limit on the first two steps)."""
    core = make_core(HEAVE)
    core.reset_one(0, "thesis")
    ipopt = NMPCController.for_env(core, settings=NMPCSettings(solver="ipopt", cold_guess="rollout"))
    heave_nmpc = NMPCController.for_env(core, settings=NMPCSettings(cold_guess="rollout"))
    assert ipopt._solver is ipopt._cold_solver and heave_nmpc._solver is not heave_nmpc._cold_solver
    state_ipopt = state_rti = None
    for _ in range(4):
        obs = core.obs.copy()
        action, state_ipopt = ipopt.predict(obs, state=state_ipopt)
        assert ipopt.last_info["nmpc_status"] == ["Solve_Succeeded"]
        action_rti, state_rti = heave_nmpc.predict(obs, state=state_rti)
        assert not heave_nmpc.last_info["nmpc_fallback"][0]
        np.testing.assert_allclose(action_rti, action, rtol=0, atol=0.1)
        core.step(action.reshape(1, -1))
    assert heave_nmpc.last_info["nmpc_status"] == ["Maximum_Iterations_Exceeded"]  # the RTI's normal end


def test_the_hold_cold_guess_puts_every_node_at_the_measured_state():
    """``cold_guess="hold"`` (the default): every node of the cold start's guess is the measured state (the
    multiple-shooting gaps are the solver's to close) and every control the fallback law's action. (The first
    default, ``"rollout"``, is exercised by the IPOPT tests above.)"""
    assert NMPCSettings().cold_guess == "hold"
    core = make_core("AUVAttitude-v0")
    hold = NMPCController.for_env(core)
    s0, u0 = np.concatenate([np.eye(3).ravel(), [0.3, -0.2, 0.1]]), np.array([0.5, -0.5, 0.2])
    guess = hold._cold_start(s0, u0)
    np.testing.assert_array_equal(guess[hold._s_index], np.broadcast_to(s0, hold._s_index.shape))
    np.testing.assert_array_equal(guess[hold._u_index], np.broadcast_to(u0, hold._u_index.shape))


def test_the_tuning_search_space_and_the_tuned_spec(tmp_path):
    """The NMPC's search space starts at the defaults exactly, every candidate keeps the RK4 substep within the
    stable length (docs/nmpc.md), and a short search writes its mission's entry, which ``tuned_settings``
    reads back; a mission with no entry is refused by name. One trial (the defaults) of one 0.25 s attitude
    episode: one controller build, ~3 s at a load of 8 (plus the provenance's torch import, which the spec test
    below pays too)."""
    from baselines.harness.tuning import NMPC_MAX_SUBSTEP, nmpc_search_space, tune_nmpc_all, vector_to_nmpc_settings
    from baselines.policies.nmpc import tuned_settings

    z0, lower, upper = nmpc_search_space()
    assert vector_to_nmpc_settings(z0) == NMPCSettings()
    for z in (lower, upper, (lower + upper) / 2):
        s = vector_to_nmpc_settings(z)
        assert s.step / s.substeps <= NMPC_MAX_SUBSTEP + 1e-12 and 4 <= s.horizon <= 12
    out = tmp_path / "nmpc_tuned.json"
    lines = []
    tune_nmpc_all(["attitude"], trials=1, seeds_per_trial=1, out=out, progress=lines.append, episode_duration=0.25)
    entry = __import__("json").loads(out.read_text())["nmpc"]["attitude"]
    assert entry["trials"] == 1 and len(entry["trials_log"]) == 1 and entry["episodes"] == 1
    assert entry["trials_log"][0]["settings"] == NMPCSettings().to_dict()  # the first trial: the defaults
    assert tuned_settings("attitude", path=out) == NMPCSettings(**entry["settings"])
    tune_nmpc_all(["attitude"], trials=1, seeds_per_trial=1, out=out, progress=lines.append, resume=True)
    assert "skipped (resume)" in lines[-1]
    with pytest.raises(ValueError, match="'heave'"):
        tuned_settings("heave", path=out)


def test_bad_settings_are_refused():
    for kwargs, name in (({"horizon": 0}, "horizon"), ({"step": -0.1}, "step"), ({"huber_delta": 0}, "huber_delta"),
                         ({"max_wall_time": 0.0}, "max_wall_time"), ({"solver": "fatrop"}, "solver"),
                         ({"hessian": "bfgs"}, "hessian"), ({"qp_solver": "hpipm"}, "qp_solver"),
                         ({"sqp_iterations": 0}, "sqp_iterations"), ({"cold_guess": "zero"}, "cold_guess"),
                         ({"jit": True}, "jit")):  # fmt: skip
        with pytest.raises(ValueError, match=name):
            NMPCSettings(**kwargs)


# --- thruster mode: the thrusts are the decision variables ---------------------------------------------------


def _thruster_core(vehicle="odin", **options):
    return TrackingCore("heave", vehicle=vehicle, action_mode="thrusters", **options)


@pytest.mark.parametrize("vehicle", ["odin", "bluerov2-heavy"])
def test_thruster_prediction_model_matches_the_env(vehicle):
    """Thruster mode's prediction (the lag exact, its mean over the interval held in RK4, B of the thrusts) over one
    control interval against the env's step (the mean thrust held over the step), from a lag state left by a first
    command, with control_dt = sim_dt = 0.01 s so that one RK4 step of the model holds the thrust the env holds.
    Tolerance 1e-6: what is left is RK4 on R's entries against the env's rkcg4 over one 0.01 s step (O(h^5)) and
    the drag smoothing (~2e-8 m/s, the wrench test above); a wrong thrust (a column of B, the lag) moves the state
    by 1e-4 or more. (At 0.05 s, one RK4 step against the env's five differs by 4e-4 on the BlueROV2, which spins
    at 1.4 rad/s here: the comparison needs equal steps.) The lag state is exact (1e-12: the same closed form)."""
    core = _thruster_core(vehicle, control_dt=0.01, sim_dt=0.01)
    nmpc = NMPCController.for_env(core, thrusters=True)
    n = core.vehicle.thrusters.n
    assert nmpc.model.nx == 18 + n and nmpc.model.nu == n
    core.reset_one(0, "thesis")
    first = np.linspace(-0.9, 0.9, n)
    core.step(first[None])
    lag = nmpc._advance_lag(np.zeros((1, n)), first[None])[0]
    np.testing.assert_allclose(lag * nmpc.model.thrust_scale, core.thrusters.thrust[0], rtol=0, atol=1e-12)
    s0 = np.concatenate([core.sim.state_array[0].copy(), lag])
    commands = np.array([0.6, -0.5, 0.3, 0.8, -0.2, 0.4, -0.7, 0.1][:n])
    core.step(commands[None])
    controls = steady_thrust(core.vehicle.thrusters, commands[None])[0] / nmpc.model.thrust_scale
    predicted = np.asarray(nmpc.model.step_function(core.control_dt, 1)(s0, controls)).ravel()
    np.testing.assert_allclose(predicted[:18], core.sim.state_array[0], rtol=0, atol=1e-6)
    np.testing.assert_allclose(predicted[18:] * nmpc.model.thrust_scale, core.thrusters.thrust[0], rtol=0, atol=1e-12)
    assert np.max(np.abs(predicted[:18] - s0[:18])) > 1e-4


def test_thruster_mode_never_commands_beyond_the_thruster_limits():
    """BlueROV2 Heavy (asymmetric T200 limits, 51.4 N forward and 39.9 N reverse, a deadband) from large errors:
    the problem's control bounds are the thrust limits, the solver's thrusts stay inside them (IPOPT relaxes
    bounds by 1e-8 relative, hence 1e-6), the commands inside [-1, 1], the delivered thrusts inside the limits,
    and some thruster saturates (the bounds were active)."""
    core = _thruster_core("bluerov2-heavy")
    nmpc = NMPCController.for_env(core, thrusters=True)
    thrusters = core.vehicle.thrusters
    lower, upper = thrusters.limits
    controls = nmpc._u_index
    np.testing.assert_array_equal(nmpc._bounds["lbx"][controls], np.broadcast_to(lower / upper, controls.shape))
    np.testing.assert_array_equal(nmpc._bounds["ubx"][controls], np.ones(controls.shape))
    Q = np.array([[-0.8, 0.6, 0.0], [-0.6, -0.8, 0.0], [0.0, 0.0, 1.0]])  # 143 degrees about b3
    core.reset_one(0, {"x": (1.0, -1.0, 0.5), "Q": Q, "v": (0.3, 0.0, -0.3), "omega": (0.5, -0.5, 1.0)})
    state, start, saturated = None, np.ones(1, bool), 0
    for _ in range(6):
        action, state = nmpc.predict(core.obs.copy(), state=state, episode_start=start)
        start = np.zeros(1, bool)
        assert not nmpc.last_info["nmpc_fallback"][0] and action.shape == (1, thrusters.n)
        thrust = state[0, 1 + thrusters.n :][controls] * upper
        assert np.all(thrust >= lower * (1 + 1e-6)) and np.all(thrust <= upper * (1 + 1e-6))
        assert np.max(np.abs(action)) <= 1.0
        core.step(action)
        delivered = core.thrusters.delivered[0]
        assert np.all(delivered >= lower - 1e-9) and np.all(delivered <= upper + 1e-9)
        saturated += int(core.thrusters.saturated[0].any())
    assert saturated >= 2


def test_thruster_mode_falls_back_to_the_allocated_geometric_law():
    """A failed solve (one IPOPT iteration) in thruster mode applies ``geometric-tuned+alloc``'s commands bit for
    bit, flagged; a wrench-mode env is refused by name."""
    core = _thruster_core()
    nmpc = NMPCController.for_env(core, thrusters=True, settings=NMPCSettings(max_iter=1))
    allocated = resolve("geometric-tuned+alloc", HEAVE).policies[0]
    core.reset_one(0, "thesis")
    action, _ = nmpc.predict(core.obs.copy())
    assert nmpc.last_info["nmpc_fallback"].tolist() == [True]
    np.testing.assert_array_equal(action, allocated.predict(core.obs.copy())[0])
    with pytest.raises(ValueError, match="action_mode"):
        NMPCController.for_env(make_core(HEAVE), thrusters=True)


@pytest.mark.slow  # 160 steps of 8 thrusters and one repeated run of 6 steps
def test_thruster_mode_converges_on_heave_and_repeats_itself():
    """ODIN in thruster mode through the ``nmpc-thrusters`` spec, from the thesis' initial error: the 8 s heave
    mission ends inside the success tolerances, with no fallback (measured: the first cold IPOPT solve converges
    from the held guess here); and the same seed gives the same commands to round-off (see below)."""
    spec = resolve("nmpc-thrusters", HEAVE)
    assert spec.options == {"action_mode": "thrusters"}
    policy = spec.policies[0]
    out = run_episodes(policy, HEAVE, [0], {"action_mode": "thrusters"}, initial_error="thesis")
    assert out["success"][0] == 1.0 and out["final_attitude_error"][0] < 0.01
    assert out["nmpc_fallbacks"][0] == 0

    def commands(seed):
        return _seeded_actions(policy, _thruster_core(num_envs=2), seed)

    first = commands(7)
    # Not to the bit: two runs of one seed in one process differed in the last bits (measured: one ulp-level
    # difference from the first RTI step on); the source is inside the QP solve and not yet found (docs/nmpc.md).
    # Tolerance 1e-9 of the command range: round-off, far below any decision (a command moves by 1e-3 or more).
    np.testing.assert_allclose(commands(7), first, rtol=0, atol=1e-9)
    assert not np.allclose(first, commands(8), rtol=0, atol=1e-3)


# --- AUVTrack-v0: the reference from the observation's preview ------------------------------------------------


def _track_core(seed=3, **kwargs):
    from auv_gym.envs.track import make_track_core

    core = make_track_core(1, **kwargs)
    core.rngs[0], _ = seeding.np_random(seed)
    core.reset_one(0)
    return core


def test_the_preview_reference_is_the_track_reference_in_the_body_frame():
    """The nodes' reference built from AUVTrack-v0's observation alone (default preview 0.5, 1, 2 s; the default
    grid's nodes every 0.25 s up to 2 s) against the env's reference at t + t_k, both relative to the vehicle in
    its body frame (the controller's frame has an arbitrary yaw; relative quantities do not see it), after 4 s of
    flight under the geometric law, on a train reference that turns (|Omega_r| up to 0.38 rad/s there). At the
    knots (0, 0.5, 1, 2 s) position and attitude agree to the float32 of the observation (1e-5); between them is
    the interpolation's error, measured 5.6 mm and 17 mrad (the 1-2 s segment's geodesic against the turning
    reference), held under 2 cm and 0.03 rad; the nodes' velocities come from the interpolant (measured within
    0.025 m/s and 0.054 rad/s, held under 0.05 and 0.1)."""
    from auv_gym import so3

    core = _track_core(seed=0)
    nmpc = NMPCController.for_env(core)
    geometric = GeometricController.for_env(core)
    assert nmpc.preview == (0.5, 1.0, 2.0)
    for _ in range(80):
        core.step(geometric.predict(core.obs.copy())[0])
    f = nmpc.parse(core.obs.astype(np.float64))
    _, rows = nmpc.preview_reference_rows(f, core.obs.astype(np.float64), 0)
    frame = rows[0, 3:12].reshape(3, 3) @ f["Q"][0]  # R_r(t) Q: the controller's vehicle attitude
    true = core.reference_rows(core.t[0] + nmpc.node_times)
    state = core.state(0)
    body_b = rows[:, :3] @ frame  # R^T (b_r - b), b = 0 in the controller's frame
    true_b = (true[:, :3] - state["b"]) @ state["R"]
    body_R = np.einsum("ji,kjl->kil", frame, rows[:, 3:12].reshape(-1, 3, 3))
    true_R = np.einsum("ji,kjl->kil", state["R"], true[:, 3:12].reshape(-1, 3, 3))
    attitude_gap = so3.angle(np.einsum("kji,kjl->kil", body_R, true_R))
    knots = np.isin(np.round(nmpc.node_times, 9), (0.0, 0.5, 1.0, 2.0))
    assert knots.sum() == 4
    np.testing.assert_allclose(body_b[knots], true_b[knots], rtol=0, atol=1e-5)
    assert np.max(attitude_gap[knots]) < 1e-5
    assert np.max(np.linalg.norm(body_b - true_b, axis=1)) < 0.02 and np.max(attitude_gap) < 0.03
    assert np.max(attitude_gap) > 1e-3  # the reference turns: the attitude's interpolation is exercised
    np.testing.assert_allclose(rows[:, 12:15], true[:, 12:15], rtol=0, atol=0.05)
    np.testing.assert_allclose(rows[:, 15:18], true[:, 15:18], rtol=0, atol=0.1)


@pytest.mark.slow  # 100 NMPC steps on AUVTrack-v0
def test_the_nmpc_tracks_auvtrack_from_the_preview():
    """Five seconds of an AUVTrack-v0 episode through the ``nmpc`` spec: no termination, no more fallbacks than
    the cold start's, and the position error at the end below the start's random error; without a preview the
    env is refused, naming the option."""
    out = run_episodes(resolve("nmpc", "AUVTrack-v0").policies[0], "AUVTrack-v0", [3], {"max_episode_steps": 100})
    assert out["steps"][0] == 100  # truncated at 100 steps, never terminated
    assert out["nmpc_fallbacks"][0] <= 2
    assert out["final_position_error"][0] < 0.05 and out["final_attitude_error"][0] < 0.05
    with pytest.raises(ValueError, match="preview_horizons"):
        NMPCController.for_env(_track_core(preview_horizons=()))
