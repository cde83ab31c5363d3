"""The thruster model in the JAX twin (auv_gym.jax.thrusters) against the numba env's thruster mode.

Tolerances, float64: the two backends evaluate the same formulas (curve, deadband, limits, the exact lag,
the failure factor, B t, then the physics) in a slightly different order of operations (B t as an XLA dot
instead of the kernel's loop in thruster order; exp from another library), so a control step differs by
round-off. The bounds are the physics twin's (tests/test_jax_physics.py): 1e-10 relative per step and 1e-8
after 1,000 steps, relative meaning max |a_jax - a_numba| over a vehicle's entries divided by max
|a_numba|; which thrusters saturate must be equal.
"""

import numpy as np
import pytest

jax = pytest.importorskip("jax")
jax.config.update("jax_enable_x64", True)
import gymnasium as gym  # noqa: E402
import jax.numpy as jnp  # noqa: E402

import auv_gym  # noqa: E402, F401  (registers the Gymnasium envs)
from auv_gym import Simulator  # noqa: E402
from auv_gym import jax as aj  # noqa: E402
from auv_gym.envs.actuation import ThrusterState  # noqa: E402
from auv_gym.envs.initial_errors import InitialErrorSampler  # noqa: E402
from auv_gym.missions import MISSIONS, initial_state  # noqa: E402
from auv_gym.vehicles import VEHICLES  # noqa: E402

PER_STEP, LONG_RUN = 1e-10, 1e-8
CONTROL_DT, SIM_DT, N_SUB = 0.05, 0.01, 5
PER_VEHICLE = 3  # states per vehicle kind


def _relative(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return (np.abs(a - b).max(axis=-1) / np.maximum(np.abs(b).max(axis=-1), 1e-300)).max()


def _stack(rows):
    return jax.tree_util.tree_map(lambda *a: jnp.stack([jnp.asarray(x) for x in a]), *rows)


def _cases(rng):
    """PER_VEHICLE random states of the heave and survey missions for each vehicle (its own parameters), random
    lag states within the thrust limits, and one failure per vehicle kind (a dead thruster from 0.5 s on, a
    weakened one from the start). Returns (X, thrust, vehicles list, their ThrusterStates, the jax pytrees)."""
    rows, kinds = [], []
    for name in ("odin", "bluerov2-heavy"):
        for k in range(PER_VEHICLE):
            mission = MISSIONS["heave" if k % 2 == 0 else "survey"]
            sampler = InitialErrorSampler(False)
            ref = mission.reference(np.array([rng.uniform(0, mission.duration)]))
            s = initial_state(mission, {key: v[None] for key, v in sampler(rng).items()}, ref)
            rows.append(np.concatenate([s["b"][0], s["R"][0].ravel(), s["nu"][0], s["Omega"][0]]))
            kinds.append(name)
    X = np.array(rows)
    states, thrust, tables = [], [], []
    for name in ("odin", "bluerov2-heavy"):
        ts = VEHICLES[name].thrusters
        st = ThrusterState(ts, PER_VEHICLE, CONTROL_DT, attitude_only=False)
        lower, upper = ts.limits
        st.thrust[:] = rng.uniform(lower, upper, (PER_VEHICLE, ts.n))
        st.onset[0, 2], st.factor[0, 2] = 0.5, 0.0
        st.onset[1, 5], st.factor[1, 5] = 0.0, 0.4
        states.append(st)
        thrust.append(st.thrust.copy())
        base = aj.Thrusters.from_set(ts)
        tables += [base._replace(onset=st.onset[i].copy(), factor=st.factor[i].copy()) for i in range(PER_VEHICLE)]
    vehicles = [VEHICLES[k].params for k in kinds]
    return X, np.concatenate(thrust), vehicles, states, _stack(tables), _stack([aj.Vehicle.from_params(p)
                                                                                 for p in vehicles])  # fmt: skip


def _numba_control_step(sim, states, commands, t):
    """One control step of the numba env's thruster mode for both vehicle groups; returns (delivered, saturated)."""
    force, torque = np.zeros((sim.num_envs, 3)), np.zeros((sim.num_envs, 3))
    for g, st in enumerate(states):
        rows = slice(g * PER_VEHICLE, (g + 1) * PER_VEHICLE)
        f, tq = np.zeros((PER_VEHICLE, 3)), np.zeros((PER_VEHICLE, 3))
        assert st.apply(np.ascontiguousarray(commands[rows]), np.full(PER_VEHICLE, t), f, tq)
        force[rows], torque[rows] = f, tq
    sim.step(force, torque, n_steps=N_SUB)
    return np.concatenate([st.delivered for st in states]), np.concatenate([st.saturated for st in states])


def test_control_step_equals_numba_thruster_mode():
    """ODIN and the BlueROV2 Heavy in one batch (both have 8 thrusters), random commands in [-1.2, 1.2] (so that
    clipping, both curves, the deadband and the limits are all reached), failures on: one control step, then
    1,000 (50 s), state, lag state, delivered thrust and saturation flags each time."""
    rng = np.random.default_rng(11)
    X, thrust, vehicles, states, thrusters, vehicle = _cases(rng)
    sim = Simulator(vehicles, integrator="rkcg4", dt=SIM_DT, num_envs=X.shape[0])
    sim.set_state(X)
    commands = rng.uniform(-1.2, 1.2, (1000,) + thrust.shape)
    commands[0, :, 0] = 0.0  # a zero command: the reverse curve at s = 0
    commands[0, :, 1] = 0.05  # inside the BlueROV2's deadband
    run = jax.jit(lambda x, th, u, t: aj.step_thrusters(x, th, u, SIM_DT, thrusters, "rkcg4", vehicle,
                                                        n_steps=N_SUB, t=t, control_dt=CONTROL_DT))  # fmt: skip
    x, th = jnp.asarray(X), jnp.asarray(thrust)
    worst = {"x": 0.0, "thrust": 0.0, "delivered": 0.0}
    for k in range(commands.shape[0]):
        delivered, saturated = _numba_control_step(sim, states, commands[k], k * CONTROL_DT)
        x, out = run(x, th, jnp.asarray(commands[k]), k * CONTROL_DT)
        th = out.thrust
        np.testing.assert_array_equal(np.asarray(out.saturated), saturated, err_msg=f"step {k}")
        if k == 0 or k == commands.shape[0] - 1:
            bound = PER_STEP if k == 0 else LONG_RUN
            lag = np.concatenate([st.thrust for st in states])
            for name, a, b in (("x", x, sim.get_state()), ("thrust", th, lag), ("delivered", out.delivered, delivered)):
                worst[name] = _relative(a, b)
                assert worst[name] <= bound, (k, name, worst[name])
    assert np.asarray(out.delivered)[0, 2] == 0.0  # the dead thruster delivers nothing after its onset


def _rollout(env, params):
    def body(state, action):
        obs, state, reward, done, info = env.step_env(None, state, action, params)
        return state, (obs, reward, done, info["truncated"], info["control"], info["thrust"], info["saturated"])

    return jax.jit(lambda state, actions: jax.lax.scan(body, state, actions)[1])


@pytest.mark.parametrize(
    ("env_id", "options", "steps"),
    [("BlueROV2Heave-v0", {}, 160), ("AUVAttitude-v0", {"action_mode": "thrusters"}, 120)],
)
def test_thruster_env_matches_gymnasium(env_id, options, steps):
    """The functional env in thruster mode against the Gymnasium env on the same seed and commands: the BlueROV2
    Heavy's heave episode to its truncation, and ODIN's attitude-only plant on its thrusters (torque only).
    Observations to 1e-6 relative (float32), rewards, the applied wrench and the thrust to 1e-10 (round-off of
    values of order 1 to 100), saturation and episode ends equal."""
    genv = gym.make(env_id, **options)
    env, params = aj.make(env_id, **options)
    assert env.action_dim == 8 and env.action_mode == "thrusters"
    genv.reset(seed=4)
    obs_j, state = env.reset_to_state(jnp.asarray(genv.unwrapped.core.sim.get_state()[0]))
    actions = np.random.default_rng(2).uniform(-1.0, 1.0, (steps, 8))
    O, Rw, D, T, C, TH, S = (np.asarray(a) for a in _rollout(env, params)(state, jnp.asarray(actions)))
    for k, a in enumerate(actions):
        obs, r, terminated, truncated, info = genv.step(a)
        np.testing.assert_allclose(O[k], obs, rtol=1e-6, atol=1e-7, err_msg=f"{env_id} step {k}")
        assert abs(Rw[k] - r) <= 1e-12, (env_id, k)
        assert np.abs(C[k] - info["control"]).max() <= 1e-10 * max(1.0, np.abs(info["control"]).max()), k
        assert np.abs(TH[k] - info["thrust"]).max() <= 1e-10 * max(1.0, np.abs(info["thrust"]).max()), k
        np.testing.assert_array_equal(S[k], info["saturated"])
        assert (bool(D[k]), bool(T[k])) == (terminated or truncated, truncated), (env_id, k)
        if terminated or truncated:
            break
    assert k == steps - 1


@pytest.mark.slow  # ~10 s of CPU (XLA compiles the forward and reverse passes of a control step)
def test_jit_vmap_grad_through_thrusters():
    """Reverse-mode gradients of the wrench (thrust and the mean over the interval, through the curve and the lag)
    with respect to the commands, a curve coefficient and the time constant equal central differences, and one
    through a control step of the physics too; vmap of the unbatched step equals the batched call. The commands
    lie away from the deadband and the limits (where the model is smooth); the steps of the differences (1e-6
    in command units, N and s) leave a truncation error under 1e-9 relative, far under the bound 1e-6."""
    ts = VEHICLES["bluerov2-heavy"].thrusters
    base = aj.Thrusters.from_set(ts)
    rng = np.random.default_rng(5)
    u0 = jnp.asarray(rng.choice([-1, 1], 8) * rng.uniform(0.3, 0.6, 8))
    th0 = jnp.asarray(rng.uniform(-10, 10, 8))
    weights = jnp.asarray(rng.normal(size=12))

    def score(u, a_forward, tau):
        p = base._replace(table=jnp.asarray(base.table).at[:, 6].set(a_forward).at[:, 11].set(tau))
        out = aj.thruster_wrench(th0, u, CONTROL_DT, p)
        return weights @ jnp.concatenate([out.force, out.torque, out.thrust[:6]])

    point = (u0, jnp.asarray(base.table[0, 6]), jnp.asarray(base.table[0, 11]))
    grads = jax.jit(jax.grad(score, argnums=(0, 1, 2)))(*point)
    f = jax.jit(score)
    for which, h in ((0, 1e-6), (1, 1e-6), (2, 1e-6)):
        size = point[which].size
        for i in range(size):
            e = jnp.zeros(size).at[i].set(h).reshape(point[which].shape)
            plus, minus = list(point), list(point)
            plus[which], minus[which] = point[which] + e, point[which] - e
            fd = (f(*plus) - f(*minus)) / (2 * h)
            g = np.ravel(grads[which])[i]
            assert abs(float(g) - float(fd)) <= 1e-6 * max(abs(float(fd)), 1e-3), (which, i, g, fd)
    x0 = jnp.asarray(_cases(rng)[0][PER_VEHICLE])
    vehicle = aj.Vehicle.from_params(VEHICLES["bluerov2-heavy"].params)
    one = lambda x, u: aj.step_thrusters(x, th0, u, CONTROL_DT, base, params=vehicle)[0]  # noqa: E731
    g = jax.jit(jax.grad(lambda u: one(x0, u)[13]))(u0)  # the sway speed after one control step
    e = jnp.zeros(8).at[0].set(1e-6)
    fd = (one(x0, u0 + e)[13] - one(x0, u0 - e)[13]) / 2e-6
    assert abs(float(g[0]) - float(fd)) <= 1e-6 * abs(float(fd)) and abs(float(fd)) > 0
    U = jnp.asarray(rng.uniform(-1, 1, (4, 8)))
    batched = jax.jit(one)(jnp.broadcast_to(x0, (4, 18)), U)
    mapped = jax.jit(jax.vmap(one, in_axes=(None, 0)))(x0, U)
    assert _relative(mapped, batched) <= 1e-15


def test_thruster_env_bad_arguments():
    with pytest.raises(ValueError, match="action_mode"):
        aj.make("AUVHeave-v0", action_mode="residual")
    with pytest.raises(ValueError, match="vehicle"):
        aj.make("AUVHeave-v0", vehicle="nautilus")
    with pytest.raises(ValueError, match="thrusters must be"):
        aj.thruster_wrench(jnp.zeros(8), jnp.zeros(8), 0.05, "odin")
