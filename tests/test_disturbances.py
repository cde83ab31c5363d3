"""Disturbances, model mismatch, sensor noise and actuator dynamics: physics, random streams,
determinism across front ends, the severity scale and bad input."""

import math

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import auv_gym  # noqa: F401
from auv_gym import ODIN, Simulator
from auv_gym import disturbances as dist
from auv_gym.disturbances import (
    PRESETS,
    Actuators,
    Current,
    Disturbances,
    ExternalDisturbance,
    ModelMismatch,
    SensorNoise,
    resolve,
    scaled,
)
from auv_gym.envs.core import TrackingCore
from auv_gym.envs.sb3 import AUVSB3VecEnv
from baselines import GeometricController

ZERO_MISMATCH = ModelMismatch(mass=0, added_mass=0, inertia=0, drag=0, trim=0, r_cb_offset=0)


def run(env, seed, steps=None, options=None):
    policy = GeometricController.for_env(env)
    obs, info = env.reset(seed=seed, options=options)
    out, infos = [obs], [info]
    for _ in range(steps or 10**9):
        obs, reward, terminated, truncated, info = env.step(policy.predict(obs)[0])
        out.append(obs)
        infos.append(info)
        if terminated or truncated:
            break
    return np.array(out), infos


def feedback(obs):
    """A closed loop computed entry by entry (so batch size cannot change its rounding): each action
    axis pushes against the observation entry at the same index, with a little cross-coupling."""
    dim = 6 if obs.shape[-1] >= 34 else 3  # the SE(3) layout has 34 entries, the attitude one 22
    a = -2.0 * obs[..., :dim] + 0.3 * np.roll(obs[..., 6 : 6 + dim], 1, axis=-1)
    return np.clip(a, -1, 1).astype(np.float32)


# --------------------------------------------------------------------------- physics of the parts


def test_nominal_is_bit_identical_to_no_disturbances():
    a, ia = run(gym.make("AUVSurvey-v0"), 3)
    b, ib = run(gym.make("AUVSurvey-v0", disturbances="nominal"), 3)
    assert np.array_equal(a, b)
    assert all(np.array_equal(x["control"], y["control"]) for x, y in zip(ia, ib, strict=True))


def test_same_seed_same_disturbed_episode_and_seeds_differ():
    env = gym.make("AUVHeave-v0", disturbances="ocean")
    a, b, c = run(env, 5)[0], run(env, 5)[0], run(env, 6)[0]
    assert np.array_equal(a, b) and not np.allclose(a, c)


def test_current_drags_the_resting_vehicle_along():
    """No control, neutral buoyancy, a constant current: drag acts on the velocity relative to the
    water, so the ground velocity tends to the current. From rest (R = I, Omega = 0, isotropic M: the
    axes decouple) each axis' gap g = c - nu obeys M g' = -|D| g |g|, so g(t) = c / (1 + |D| c t / M)
    exactly; rkcg4 at dt = 0.05 matches it to 1e-9 m/s, and the gap shrinks like 1/t."""
    current = np.array([0.3, -0.2, 0.1])
    body = ODIN.replace(buoyancy=ODIN.weight, r_cb=(0, 0, 0))
    sim = Simulator(body, dt=0.05)
    sim.current = current
    for t in (10.0, 120.0):
        sim.step(np.zeros(3), np.zeros(3), n_steps=int(round((t - sim.t) / 0.05)))
        D, M = np.abs(body.D_nu), body.M[0, 0]
        gap = current / (1 + D * np.abs(current) * t / M)
        assert np.allclose(current - sim.R[0] @ sim.nu[0], gap, atol=1e-9)
    assert np.all(np.abs(gap) < 0.15 * np.abs(current))


def test_env_current_moves_the_uncontrolled_vehicle_horizontally():
    """Through the env (ODIN 1.3 N buoyant, so the vertical differs), zero thrust, a constant drawn
    current: the horizontal gap follows the same exact law as above (axes decoupled, R = I); rkcg4
    at sim_dt = 0.01 over 15 s: 1e-6 m/s."""
    config = Disturbances(current=Current(mean_speed=0.25, vertical=0.0, sigma=0.0, bound=0.3))
    env = gym.make("AUVHeave-v0", disturbances=config, duration=15.0, max_episode_steps=300)  # 15 s of 0.05 s
    _, info = env.reset(seed=1, options={"initial_error": {}})
    c = np.array(info["disturbance"]["current_mean"])[:2]
    for _ in range(300):
        env.step(np.zeros(6, np.float32))
    state = env.unwrapped.state
    gap = c / (1 + np.abs(ODIN.D_nu[:2]) * np.abs(c) * 15.0 / ODIN.M[0, 0])
    assert np.allclose(c - (state["R"] @ state["nu"])[:2], gap, atol=1e-6)
    assert np.linalg.norm(c) > 0.05 and np.linalg.norm(gap) < 0.5 * np.linalg.norm(c)


def test_external_disturbance_and_current_stay_within_bounds():
    config = Disturbances(current=Current(mean_speed=0.3, sigma=0.2, bound=0.35), external=ExternalDisturbance())
    venv = gym.make_vec("AUVHeave-v0", num_envs=16, disturbances=config)
    venv.reset(seed=0)
    state = venv.unwrapped.core.dist
    e = config.external
    for _ in range(200):
        venv.step(np.zeros((16, 6), np.float32))
        assert np.all(np.linalg.norm(state.current, axis=1) <= config.current.bound * (1 + 1e-15))
        assert np.all(np.abs(state.force) <= e.force_bound) and np.all(np.abs(state.torque) <= e.torque_bound)
    assert np.abs(state.force).max() > 1.0  # and they are not trivially zero


def test_external_sinusoid_recurrence_matches_the_sine():
    """The sinusoid advances by rotating its (sin, cos) pair each step instead of calling sin: after
    12,000 steps (the attitude mission's 600 s) it still equals amp sin(2 pi t / period + phase) to
    1e-9 N (round-off grows like sqrt(steps) x 1e-16 relative; measured ~1e-12)."""
    e = ExternalDisturbance(amplitude=8.0, noise=0.0, force_bound=100.0)
    core = TrackingCore("heave", num_envs=3, disturbances=Disturbances(external=e), max_episode_steps=20_000)
    for i in range(3):
        core.rngs[i] = np.random.default_rng(i)
        core.reset_one(i)
    F = core.dist._F
    amp, phase = (
        F[dist._AMP : dist._AMP + 6].copy(),
        np.arctan2(F[dist._SIN : dist._SIN + 6], F[dist._COS : dist._COS + 6]),
    )
    period = np.array([r["external_period"] for r in core.reset_reports]).T
    for _ in range(12_000):
        core.dist.advance()
    t = 12_000 * core.control_dt
    expected = np.clip(amp * np.sin(2 * np.pi * t / period + phase), -100, 100)
    assert np.abs(F[dist._EXT : dist._EXT + 6] - expected).max() < 1e-9


def test_mismatch_parameters_within_ranges_trimmed_and_reported():
    """The mass moves the inertia, not the net weight: W - B is the nominal W - B plus the trim draw
    alone (to round-off, 1e-9 N), W / m stays g, and the simulated rows are the reported draw."""
    m = ModelMismatch()
    env = gym.make("AUVHeave-v0", disturbances=Disturbances(mismatch=m))
    trims = []
    for seed in range(20):
        _, info = env.reset(seed=seed)
        p = info["disturbance"]["params"]
        assert abs(p["mass"] / ODIN.mass - 1) <= m.mass
        assert abs(p["trim"]) <= m.trim * ODIN.weight
        assert p["weight"] - p["buoyancy"] == pytest.approx(ODIN.weight - ODIN.buoyancy + p["trim"], abs=1e-9)
        assert p["weight"] / p["mass"] == pytest.approx(ODIN.weight / ODIN.mass, rel=1e-15)
        assert np.all(np.abs(np.array(p["inertia"]) / np.array(ODIN.inertia) - 1) <= m.inertia)
        assert np.all(np.abs(np.array(p["drag"]) / np.array(ODIN.drag) - 1) <= m.drag)
        assert np.all(np.abs(np.array(p["r_cb"]) - np.array(ODIN.r_cb)) <= m.r_cb_offset)
        assert np.all(np.abs(np.array(p["added_mass"]) / 70.0 - 1) <= m.added_mass + 1e-12)
        simulated = env.unwrapped.core.sim.params_array()[0]
        assert simulated[0] == pytest.approx(p["mass"] + p["added_mass"][0], rel=1e-15)  # the simulated M[0, 0]
        trims.append(p["trim"])
    assert np.ptp(trims) > m.trim * ODIN.weight  # the trim does vary: +-12 N in "ocean"


def test_mismatch_sample_is_the_envs_draw():
    """One implementation: ModelMismatch.sample (a VehicleParams) and the envs' packed rows agree for
    the same uniforms: every entry bit for bit but the inverses, which the envs take by cofactors
    and VehicleParams by LAPACK (1e-15 relative: a few ulps of these well-conditioned 3x3 matrices).
    Zero ranges give the nominal vehicle's row exactly, full added-mass matrices included."""
    from auv_gym.params import P_JINV, P_MINV

    full = ODIN.replace(added_mass=[[60.0, 5.0, 0.0], [5.0, 80.0, 0.0], [0.0, 0.0, 90.0]])
    inverses = np.r_[P_MINV : P_MINV + 9, P_JINV : P_JINV + 9]
    for params in (ODIN, full):
        u = np.random.default_rng(3).random(dist._EPISODE_UNIFORMS)
        row, rep = params.packed().copy(), np.zeros(dist._R_SIZE)
        e = dist.episode_constants(PRESETS["ocean"], 0.05)
        dist._draw_episode(u, dist._nominal_vector(params), e, row, rep)
        sampled = PRESETS["ocean"].mismatch.sample(params, np.random.default_rng(3)).packed()
        rest = np.setdiff1d(np.arange(row.size), inverses)
        assert np.array_equal(row[rest], sampled[rest]) and not np.array_equal(row, params.packed())
        assert np.allclose(row[inverses], sampled[inverses], rtol=1e-15, atol=0)
        zero = params.packed().copy()
        dist._draw_episode(u, dist._nominal_vector(params), dist.episode_constants(Disturbances(mismatch=ZERO_MISMATCH),
                                                                                   0.05), zero, rep)  # fmt: skip
        assert np.array_equal(zero, params.packed())


def test_sensor_noise_perturbs_observations_not_the_truth():
    clean = gym.make("AUVHeave-v0")
    noisy = gym.make("AUVHeave-v0", disturbances=Disturbances(sensor_noise=PRESETS["ocean"].sensor_noise))
    o1, i1 = clean.reset(seed=2)
    o2, i2 = noisy.reset(seed=2)
    assert i1["position_error"] == i2["position_error"]  # same initial state (noise drawn afterwards)
    assert not np.allclose(o1, o2)
    Q = o2[3:12].reshape(3, 3).astype(float)
    assert np.allclose(Q.T @ Q, np.eye(3), atol=1e-6)  # float32 rounding of a rotation
    assert noisy.observation_space.contains(o2)


def test_sensor_noise_statistics():
    """The position-error noise has the configured standard deviation: 256 vehicles x 40 steps at
    rest with a constant true error, std within 5 % of 0.02 m (the standard error of a std from
    30,000 samples is 0.4 %), mean within 3 standard errors of the truth."""
    sigma = 0.02
    venv = gym.make_vec("AUVHeave-v0", num_envs=256, disturbances=Disturbances(sensor_noise=SensorNoise()))
    venv.reset(seed=0, options={"initial_error": {"x": [0.1, 0.0, 0.0]}})
    core = venv.unwrapped.core
    samples = []
    for _ in range(40):
        core.observe()  # same true state, fresh noise
        samples.append(core.obs[:, 0:3].astype(float))
    x = np.array(samples) - np.array([0.1, 0.0, 0.0])
    assert abs(x.std() / sigma - 1) < 0.05
    assert np.abs(x.mean(axis=(0, 1))).max() < 3 * sigma / math.sqrt(x[..., 0].size)


def test_actuator_lag_and_saturation():
    config = Disturbances(actuators=Actuators(tau=0.2, limits=(50, 50, 50, 10, 10, 10)))
    env = gym.make("AUVHeave-v0", disturbances=config)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.ones(6, np.float32))
    assert np.allclose(info["control"][:3], 150 * (1 - np.exp(-0.05 / 0.2)))  # first-order response
    for _ in range(20):
        _, _, _, _, info = env.step(np.ones(6, np.float32))
    assert np.allclose(info["control"], [50, 50, 50, 10, 10, 10])  # saturated


def test_ocean_degrades_the_geometric_law_but_it_still_tracks():
    """The thesis' law, designed on the nominal model, loses accuracy in the ocean preset yet
    neither diverges nor loses its attitude on Mission 1 (numbers in docs/results.md)."""
    nominal = run(gym.make("AUVHeave-v0"), 0, options={"initial_error": "thesis"})[1][-1]
    ocean = run(gym.make("AUVHeave-v0", disturbances="ocean"), 0, options={"initial_error": "thesis"})[1][-1]
    assert ocean["position_error"] > nominal["position_error"]
    assert ocean["position_error"] < 0.2 and ocean["attitude_error"] < 0.2


# --------------------------------------------------------------------------- random streams


def streams(seed, n):
    """n xoshiro256++ states (4, n), seeded as the envs seed theirs (raw 64-bit words of np_random)."""
    return np.random.default_rng(seed).bit_generator.random_raw(4 * n).reshape(4, n)


def _xoshiro_reference(state, count):
    """xoshiro256++ as published (Blackman & Vigna), in plain Python integers."""
    s, mask, out = [int(x) for x in state], (1 << 64) - 1, []

    def rotl(x, k):
        return ((x << k) | (x >> (64 - k))) & mask

    for _ in range(count):
        out.append((rotl((s[0] + s[3]) & mask, 23) + s[0]) & mask)
        t = (s[1] << 17) & mask
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = rotl(s[3], 45)
    return out


def test_xoshiro_matches_the_reference_algorithm():
    S = streams(0, 3)
    start = S.copy()
    got = np.array([[dist._next_raw(S, i) for _ in range(50)] for i in range(3)], dtype=np.uint64)
    for i in range(3):
        assert got[i].tolist() == _xoshiro_reference(start[:, i], 50)


def test_normals_are_standard_normal():
    """10^6 ziggurat normals from 1000 streams: Kolmogorov-Smirnov against N(0, 1) (fixed seed, so
    deterministic: p = 0.3 here; a wrong layer table shows as p < 1e-6), mean and variance within 4
    standard errors, and the tail beyond 3.5 sigma (where the ziggurat's exponential tail and wedges
    take over) within 4 binomial standard errors of its probability."""
    S = streams(1, 1000)
    Z = np.empty((1000, 1000))
    dist.fill_normals(S, Z, np.empty_like(Z, dtype=np.uint64))
    x = Z.ravel()
    assert stats.kstest(x, "norm").pvalue > 0.01
    se = 1 / math.sqrt(x.size)
    assert abs(x.mean()) < 4 * se and abs(x.var() - 1) < 4 * math.sqrt(2) * se
    p = 2 * stats.norm.sf(3.5)
    assert abs(np.mean(np.abs(x) > 3.5) - p) < 4 * math.sqrt(p / x.size)


def test_a_stream_does_not_depend_on_the_batch():
    """fill_normals on 37 streams at once (the vectorised loop) equals each stream drawn alone."""
    S = streams(2, 37)
    alone = []
    for i in range(37):
        Si = S[:, i : i + 1].copy()
        Z = np.empty((40, 1))
        dist.fill_normals(Si, Z, np.empty((40, 1), np.uint64))
        alone.append(Z[:, 0])
    Z = np.empty((40, 37))
    dist.fill_normals(S, Z, np.empty((40, 37), np.uint64))
    assert np.array_equal(Z, np.array(alone).T)


def test_vehicle_trajectory_does_not_depend_on_n_or_neighbours():
    """In "ocean", env 17 of a batch of 37 (seeded 100 + 17; SIMD physics) equals a batch of one seeded
    117 (scalar physics), bit for bit, over 40 steps and two autoresets."""
    kw = dict(disturbances="ocean", duration=0.75, max_episode_steps=15)
    big, one = gym.make_vec("AUVHeave-v0", num_envs=37, **kw), gym.make_vec("AUVHeave-v0", num_envs=1, **kw)
    obs_big, _ = big.reset(seed=100)
    obs_one, _ = one.reset(seed=117)
    for _ in range(40):
        assert np.array_equal(obs_big[17], obs_one[0])
        obs_big, r_big, *_ = big.step(feedback(obs_big))
        obs_one, r_one, *_ = one.step(feedback(obs_one))
        assert r_big[17] == r_one[0]
    assert np.array_equal(big.unwrapped.core.sim.state_array[17], one.unwrapped.core.sim.state_array[0])


def _episodes_single(env_id, seed, count, kw):
    env = gym.make(env_id, **kw)
    episodes = []
    obs, _ = env.reset(seed=seed)
    for _ in range(count):
        observations, rewards = [obs], []
        while True:
            obs, r, te, tr, _ = env.step(feedback(obs))
            observations.append(obs)
            rewards.append(r)
            if te or tr:
                break
        episodes.append((np.array(observations), np.array(rewards)))
        obs, _ = env.reset()
    return episodes


def _episodes_vector(env_id, seed, n, count, kw):
    venv = gym.make_vec(env_id, num_envs=n, **kw)
    obs, _ = venv.reset(seed=seed)
    current = [([o], []) for o in obs]
    done = [[] for _ in range(n)]
    ended = np.zeros(n, dtype=bool)
    while min(len(d) for d in done) < count:
        obs, r, te, tr, _ = venv.step(feedback(obs))
        for i in range(n):
            if ended[i]:  # NEXT_STEP autoreset: this step's observation starts the next episode
                current[i] = ([obs[i]], [])
            else:
                current[i][0].append(obs[i])
                current[i][1].append(r[i])
                if te[i] or tr[i]:
                    done[i].append((np.array(current[i][0]), np.array(current[i][1])))
        ended = te | tr
    return done


def _episodes_sb3(env_id, seed, n, count, kw):
    venv = AUVSB3VecEnv(env_id, n, **kw)
    venv.seed(seed)
    obs = venv.reset()
    current = [([o], []) for o in obs]
    done = [[] for _ in range(n)]
    while min(len(d) for d in done) < count:
        obs, r, dones, infos = venv.step(feedback(obs))
        for i in range(n):
            if dones[i]:
                current[i][0].append(infos[i]["terminal_observation"])
                current[i][1].append(r[i])
                done[i].append((np.array(current[i][0]), np.array(current[i][1])))
                current[i] = ([obs[i]], [])
            else:
                current[i][0].append(obs[i])
                current[i][1].append(r[i])
    return done


@pytest.mark.parametrize(
    "env_id, preset",
    [("AUVHeave-v0", "nominal"), ("AUVHeave-v0", "ocean"), ("AUVHeave-v0", "ocean-train"), ("AUVAttitude-v0", "ocean")],
)
def test_single_vector_and_sb3_give_the_same_episodes(env_id, preset):
    """Every episode, after several autoresets, is the same in the single env, the native vector env
    (NEXT_STEP: its ignored step draws from the finished episode's streams only) and the SB3 VecEnv
    (immediate reset), bit for bit: observations and rewards. 3 envs, 4 episodes of 10 steps each."""
    kw = dict(disturbances=preset, duration=0.5, max_episode_steps=10)
    n, seed, count = 3, 21, 4
    vector, sb3 = _episodes_vector(env_id, seed, n, count, kw), _episodes_sb3(env_id, seed, n, count, kw)
    for i in range(n):
        single = _episodes_single(env_id, seed + i, count, kw)
        for k in range(count):
            for other in (vector[i][k], sb3[i][k]):
                assert np.array_equal(single[k][0], other[0]), (i, k)
                assert np.array_equal(single[k][1].astype(np.float32), other[1].astype(np.float32)), (i, k)
        assert not np.array_equal(single[0][0][0], single[1][0][0])  # episodes do differ


def test_sensor_noise_leaves_the_world_draws_unchanged():
    """Separate streams: turning sensor noise off does not change the current or the mismatch drawn."""
    with_noise = TrackingCore("heave", disturbances="ocean")
    without = TrackingCore("heave", disturbances=resolve({"sensor_noise": None}))
    for core in (with_noise, without):
        core.rngs[0] = np.random.default_rng(5)
        core.reset_one(0)
        core.step(np.zeros((1, 6)))
    drawn = [{k: v for k, v in core.reset_reports[0].items() if k != "world"} for core in (with_noise, without)]
    assert drawn[0] == drawn[1]  # the names differ: "ocean" and the override's
    assert np.array_equal(with_noise.dist.current, without.dist.current)


# --------------------------------------------------------------------------- severity


def test_severity_scales_every_range():
    ocean = PRESETS["ocean"]
    assert scaled("ocean", 1) == ocean
    double = scaled("ocean", 2)
    for part in ("current", "external", "mismatch", "sensor_noise", "actuators"):
        a, b = getattr(ocean, part), getattr(double, part)
        for name in type(a).RANGES:
            assert getattr(b, name) == 2 * getattr(a, name), (part, name)
    assert double.current.tau == ocean.current.tau and double.external.period_min == ocean.external.period_min
    assert double.severity == 2 and scaled(double, 0.5) == ocean
    assert scaled("ocean", 0).active is False and scaled(None, 3) is None


def test_severity_zero_is_the_nominal_world_bit_for_bit():
    a, ia = run(gym.make("AUVSurvey-v0"), 4)
    b, ib = run(gym.make("AUVSurvey-v0", disturbances="ocean", severity=0), 4)
    assert np.array_equal(a, b)
    assert all(np.array_equal(x["control"], y["control"]) for x, y in zip(ia, ib, strict=True))


def test_severity_orders_the_damage():
    """Common random numbers: one seed, severities 0.5 < 1 < 2 of "ocean" on Mission 1 with the
    geometric law: the RMS position error grows with severity."""
    rms = []
    for severity in (0.5, 1.0, 2.0):
        _, infos = run(gym.make("AUVHeave-v0", disturbances="ocean", severity=severity), 7)
        rms.append(math.sqrt(np.mean([i["position_error"] ** 2 for i in infos])))
    assert rms[0] < rms[1] < rms[2]


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(disturbances="ocean", severity=-1), "severity must be a finite number >= 0"),
        (dict(disturbances="ocean", severity=float("nan")), "severity"),
        (dict(disturbances="ocean", severity=float("inf")), "severity"),
        (dict(disturbances="ocean", severity="2"), "severity must be a real number"),
        (dict(disturbances="ocean", severity=True), "severity must be a real number"),
        (dict(severity=2), "severity=2 scales the disturbances, but disturbances is None"),
        (dict(disturbances="storm"), "unknown disturbances preset"),
        (dict(disturbances="ocean", severity=4), "severity=4 scales 'ocean' out of range: ModelMismatch.drag"),
        (
            dict(disturbances=Disturbances(mismatch=ModelMismatch(trim=0.1)), severity=1.3),
            "disturbances 'custom' at severity=1.3: ModelMismatch.trim=0.13 lets",
        ),
        (dict(disturbances=Disturbances(mismatch=ModelMismatch(trim=0.2))), "ModelMismatch.trim=0.2 lets"),
        (dict(disturbances=Disturbances(mismatch=ModelMismatch(mass=0.9, trim=0.11))), "buoyancy non-positive"),
        (dict(disturbances={"current": {"mean_speed": 0.1}}), "part 'current' must be an auv_gym.disturbances.Current"),
        (dict(disturbances={"mismatch": 0.05}), "part 'mismatch' must be an auv_gym.disturbances.ModelMismatch"),
    ],
)
def test_bad_world_fails_at_construction(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        gym.make("AUVHeave-v0", **kwargs)


def test_trim_limit_applies_to_the_weakest_force_axis_only_with_translation():
    """A trim the thrusters could not hold fails on an SE(3) mission, against custom limits too; the
    attitude mission (translation locked) takes it."""
    weak = Disturbances(mismatch=ModelMismatch(trim=0.05), actuators=Actuators(limits=(150, 40, 150, 60, 60, 60)))
    with pytest.raises(ValueError, match="force limit 40 N"):
        gym.make("AUVHeave-v0", disturbances=weak)
    gym.make("AUVAttitude-v0", disturbances=Disturbances(mismatch=ModelMismatch(trim=0.2))).reset(seed=0)


@pytest.mark.parametrize(
    "value, message",
    [
        ("storm", "unknown disturbances preset"),
        ({"waves": 1}, "unknown parts"),
        (3, "must be None, a preset name"),
        (Disturbances(current=None, mismatch=None), None),
    ],
)
def test_resolve(value, message):
    if message is None:
        assert resolve(value) is None  # nothing active: the nominal world
        return
    with pytest.raises(ValueError, match=message):
        resolve(value)


@pytest.mark.parametrize(
    "build, message",
    [
        (lambda: Current(tau=0), "Current.tau must be a finite number > 0"),
        (lambda: Current(bound=-1), "Current.bound"),
        (lambda: Current(mean_speed="0.2"), "Current.mean_speed must be a real number"),
        (lambda: ModelMismatch(mass=1.5), "relative range"),
        (lambda: ModelMismatch(trim=float("nan")), "ModelMismatch.trim"),
        (lambda: ExternalDisturbance(period_min=0), "period_min"),
        (lambda: ExternalDisturbance(period_min=30), "period_min <= period_max"),
        (lambda: Actuators(limits="big"), "Actuators.limits must be 6 finite numbers"),
        (lambda: Disturbances(sensor_noise={"position": 0.1}), "part 'sensor_noise' must be"),
    ],
)
def test_invalid_parts(build, message):
    with pytest.raises(ValueError, match=message):
        build()


def test_severity_through_the_command_line(capsys):
    from baselines.cli import main

    assert main(["evaluate", "--policy", "geometric", "--env", "AUVHeave-v0", "--episodes", "2",
                 "--disturbances", "ocean", "--severity", "0.5"]) == 0  # fmt: skip
    assert "return" in capsys.readouterr().out
    assert main(["evaluate", "--policy", "geometric", "--env", "AUVHeave-v0", "--severity", "-1"]) == 2
    assert "--severity" in capsys.readouterr().err
    assert main(["evaluate", "--policy", "geometric", "--env", "AUVHeave-v0", "--severity", "2"]) == 2
    assert "disturbances" in capsys.readouterr().err


def test_reset_report_names_the_world_and_its_severity():
    """A logged draw says which world drew it: the preset's name, the severity it was scaled by."""
    _, info = gym.make("AUVSurge-v0", disturbances="ocean", severity=0.5).reset(seed=0)
    assert info["disturbance"]["world"] == "ocean" and info["disturbance"]["severity"] == 0.5
    _, info = gym.make("AUVSurge-v0", disturbances="ocean-train").reset(seed=0)
    assert info["disturbance"]["world"] == "ocean-train" and info["disturbance"]["severity"] == 1.0
    custom = Disturbances(current=Current(mean_speed=0.25, vertical=0.0, sigma=0.0, bound=0.3))
    _, info = gym.make("AUVHeave-v0", disturbances=custom).reset(seed=0)
    assert info["disturbance"]["world"] == "custom"
    assert set(info["disturbance"]) == {"world", "severity", "current_mean"}


def test_mismatch_scales_the_linear_drag_by_its_axis_quadratic_factor():
    """The BlueROV2 Heavy's linear damping is perturbed with its quadratic drag: one factor per axis (no
    draw added, so every other draw is unchanged); ODIN's zero linear drag stays zero."""
    from auv_gym.params import BLUEROV2_HEAVY, P_DRAG, P_LDRAG

    env = gym.make("BlueROV2Heave-v0", disturbances="ocean").unwrapped
    env.reset(seed=2)
    row = env.core.dist.param_rows[0]
    linear, quadratic = np.array(BLUEROV2_HEAVY.linear_drag), np.array(BLUEROV2_HEAVY.drag)
    has = linear != 0
    factor = row[P_DRAG : P_DRAG + 6] / quadratic
    assert np.ptp(factor) > 0.01  # the draw moved the drag
    np.testing.assert_allclose(row[P_LDRAG : P_LDRAG + 6][has] / linear[has], factor[has], rtol=1e-14)
    assert np.all(row[P_LDRAG : P_LDRAG + 6][~has] == 0)
    odin = gym.make("AUVHeave-v0", disturbances="ocean").unwrapped
    odin.reset(seed=2)
    assert np.all(odin.core.dist.param_rows[0, P_LDRAG : P_LDRAG + 6] == 0)
