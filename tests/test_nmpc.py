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


@pytest.mark.slow  # 24 solves per run, three runs
def test_same_seed_same_actions(heave_nmpc):
    """Two runs of 6 steps from the same seed (fresh cores, the policy's memory reset by episode_start) give
    the same actions to the bit: the NMPC is deterministic (iteration limits, not wall-clock deadlines)."""

    def actions(seed):
        core = TrackingCore("heave", num_envs=2)
        for i in range(2):
            core.rngs[i], _ = seeding.np_random(seed + i)
            core.reset_one(i)
        state, start, out = None, np.ones(2, bool), []
        for _ in range(6):
            a, state = heave_nmpc.predict(core.obs.copy(), state=state, episode_start=start)
            start = np.zeros(2, bool)
            out.append(a)
            core.step(a)
        return np.array(out)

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


def test_bad_settings_and_the_track_env_are_refused():
    for kwargs, name in (({"horizon": 0}, "horizon"), ({"step": -0.1}, "step"), ({"huber_delta": 0}, "huber_delta"),
                         ({"max_wall_time": 0.0}, "max_wall_time"), ({"solver": "fatrop"}, "solver"),
                         ({"hessian": "bfgs"}, "hessian"), ({"qp_solver": "hpipm"}, "qp_solver"),
                         ({"sqp_iterations": 0}, "sqp_iterations"), ({"cold_guess": "zero"}, "cold_guess"),
                         ({"jit": True}, "jit")):  # fmt: skip
        with pytest.raises(ValueError, match=name):
            NMPCSettings(**kwargs)
    with pytest.raises(ValueError, match="AUVTrack-v0"):
        NMPCController.for_env(make_core("AUVTrack-v0"))
