"""Benchmark of the environments against Gymnasium's own (a minute or two on a 2-core machine).

Prints a markdown table: single env.step against Pendulum-v1, the native vector env against
SyncVectorEnv of single envs, the SB3 VecEnv, the "ocean" world against the nominal one (with the
machine's load, as ``uptime`` gives it), full-torque actions (an episode end every few steps) against
zero actions, sustained random actions in long episodes (an exploring agent) against zero actions, the
physics at N = 4096, the SB3 VecEnv's step against the native vector env's, thruster actions against
wrench actions, the estimated observation against the true one, and the time per rgb_array frame; each
target of issues 23, 25 and 28 beside its figure, the CPU model in the header. ``--only thrusters`` and
``--only estimated`` print that line alone.
"""

from __future__ import annotations

import argparse
import os
import time

import gymnasium as gym
import numpy as np

import auv_gym  # noqa: F401
from auv_gym.envs.sb3 import AUVSB3VecEnv
from baselines.io import cpu_model


def best_of(fn, repeats=3):
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return min(out)


def single_step_times(env_ids, steps=10_000, rounds=5):
    """Seconds per ``gym.make(id).step`` (wrappers and resets included, zero actions) of each env id,
    best of ``rounds``, the envs timed in turn in each round (so that a changing machine load hits all
    alike)."""
    envs = {env_id: gym.make(env_id) for env_id in env_ids}
    best = {}
    for _ in range(rounds):
        for env_id, env in envs.items():
            env.reset(seed=0)
            action = np.zeros(env.action_space.shape, np.float32)
            start = time.perf_counter()
            for _ in range(steps):
                _, _, terminated, truncated, _ = env.step(action)
                if terminated or truncated:
                    env.reset()
            best[env_id] = min(best.get(env_id, np.inf), (time.perf_counter() - start) / steps)
    return best


def vector_throughput(venv, steps):
    venv.reset(seed=0)
    actions = np.zeros(venv.action_space.shape, np.float32)
    venv.step(actions)

    def loop():
        for _ in range(steps):
            venv.step(actions)

    return venv.num_envs * steps / best_of(loop)


def sb3_throughput(n, steps):
    venv = AUVSB3VecEnv("AUVHeave-v0", n)
    venv.reset()
    actions = np.zeros((n, 6), np.float32)

    def loop():
        for _ in range(steps):
            venv.step(actions)

    return n * steps / best_of(loop)


def ocean_ratio(n=1024, steps=60, rounds=5):
    """Native vector env throughput of AUVHeave-v0 at N = n in the "ocean" world and in the nominal
    one, measured in alternation (best of ``rounds`` each), so that a changing machine load hits both
    alike. Returns {(world, what, clock): env-steps/s} for world "nominal" / "ocean", what "stepping"
    (``steps`` steps) / "episode" (one whole episode, 160 steps, then the step that autoresets all n
    envs: resets included), clock "wall" / "cpu" (this process's CPU time, which other jobs on a
    shared machine disturb far less)."""
    envs = {world: gym.make_vec("AUVHeave-v0", num_envs=n, disturbances=world) for world in ("nominal", "ocean")}
    actions = np.zeros((n, 6), np.float32)
    best = {}

    def timed(key, count, venv):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(count):
            venv.step(actions)
        for clock, elapsed in (("wall", time.perf_counter() - t0), ("cpu", time.process_time() - c0)):
            best[key + (clock,)] = max(best.get(key + (clock,), 0.0), n * count / elapsed)

    for _ in range(rounds):
        for world, venv in envs.items():
            venv.reset(seed=0)
            venv.step(actions)
            timed((world, "stepping"), steps, venv)
            venv.reset(seed=0)
            timed((world, "episode"), venv.unwrapped.core.mission_steps + 1, venv)
    return best


def thruster_ratio(env_id="AUVHeave-v0", n=1024, steps=60, rounds=5):
    """Native vector env throughput of ``env_id`` at N = n with ``action_mode="thrusters"`` (eight
    commands at 0.3: curve, lag, allocation matrix per step) and with wrench actions (at 0.3 per axis),
    ``steps`` steps each, in alternation in this process (best of ``rounds``), per CPU second and per
    wall second. Returns {(mode, clock): env-steps/s}."""
    envs = {mode: gym.make_vec(env_id, num_envs=n, action_mode=mode) for mode in ("direct", "thrusters")}
    best = {}
    for _ in range(rounds):
        for mode, venv in envs.items():
            actions = np.full(venv.action_space.shape, 0.3, np.float32)
            venv.reset(seed=0)
            venv.step(actions)
            t0, c0 = time.perf_counter(), time.process_time()
            for _ in range(steps):
                venv.step(actions)
            for clock, elapsed in (("wall", time.perf_counter() - t0), ("cpu", time.process_time() - c0)):
                best[(mode, clock)] = max(best.get((mode, clock), 0.0), n * steps / elapsed)
    return best


def print_thruster_ratio() -> None:
    """The thruster-mode line of the table (target: >= 0.8 of the wrench mode's throughput)."""
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    r = thruster_ratio()
    for clock in ("cpu", "wall"):
        thrusters, direct = r[("thrusters", clock)], r[("direct", clock)]
        ratio = f"{thrusters / direct:.2f} ({thrusters:,.0f} / {direct:,.0f} env-steps/s)"
        print(f"| thrusters / wrench actions, AUVHeave-v0 native vector env N = 1024, per {clock} second (load "
              f"{load}) | {ratio} | >= 0.80 |")  # fmt: skip


def estimated_ratio(env_id="AUVHeave-v0", n=1024, steps=30, rounds=7):
    """Native vector env throughput of ``env_id`` at N = n with ``observation="estimated"`` (sensors and
    navigation filter, docs/sensors.md) over the true observation's, zero actions, ``steps`` steps each
    in alternation in this process, per CPU second: the ratio of each round (issue 25's target: >= 0.5)."""
    envs = {mode: gym.make_vec(env_id, num_envs=n, observation=mode) for mode in ("true", "estimated")}
    actions = np.zeros((n, envs["true"].single_action_space.shape[0]), np.float32)
    for venv in envs.values():  # compiles and first reset, untimed
        venv.reset(seed=0)
        for _ in range(5):
            venv.step(actions)
    ratios = []
    for _ in range(rounds):
        cpu = {}
        for mode, venv in envs.items():
            c0 = time.process_time()
            for _ in range(steps):
                venv.step(actions)
            cpu[mode] = time.process_time() - c0
        ratios.append(cpu["true"] / cpu["estimated"])
    return ratios


def print_estimated_ratio() -> None:
    """The estimated-observation line of the table."""
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    r = np.array(estimated_ratio())
    print(f'| observation="estimated" / "true", AUVHeave-v0 native vector env N = 1024, zero actions, per cpu second, '
          f"stepped in alternation (load {load}) | median {np.median(r):.2f} ({r.min():.2f} to {r.max():.2f} over "
          f"{len(r)} rounds) | >= 0.50 |")  # fmt: skip


def saturated_ratio(env_id, n=1024, steps=300, rounds=3):
    """Native vector env throughput of ``env_id`` at N = n with full-torque actions (every axis +1:
    episodes end by divergence every few steps, so the autoreset works all the time) and with zero
    actions (no episode ends), ``steps`` steps each, measured in alternation (best of ``rounds``) so that
    a changing machine load hits both alike. 60 s episodes, as an RL run's. Returns (saturated, zero
    env-steps/s per CPU second, episode ends per saturated run)."""
    venv = gym.make_vec(env_id, num_envs=n, duration=60, max_episode_steps=1200)
    best, ends = {}, 0
    for _ in range(rounds):
        for fill in (1.0, 0.0):
            venv.reset(seed=0)
            actions = np.full(venv.action_space.shape, fill, np.float32)
            venv.step(actions)
            count, start = 0, time.process_time()
            for _ in range(steps):
                _, _, terminated, truncated, _ = venv.step(actions)
                count += int(terminated.sum() + truncated.sum())
            best[fill] = max(best.get(fill, 0.0), n * steps / (time.process_time() - start))
            ends = count if fill else ends
    return best[1.0], best[0.0], ends


def exploration_ratio(n, steps=600, warmup=200, rounds=3):
    """Native vector env throughput of AUVHeave-v0 at N = n under sustained uniform random actions in long
    episodes (``duration=1e4``, no TimeLimit in reach), as an exploring agent produces, against zero
    actions, per CPU second after ``warmup`` steps (the rates and errors have grown by then; vehicles
    that drift past the termination limits are reset, as in training). Two envs, one per load, step in
    alternation, one step each in turn, so that the neighbours' load (which moves these figures by up to
    2x on a shared machine) hits both alike. Returns (the ratio of each round, zero-action env-steps/s of
    the last round, episode ends per random run)."""
    envs = {kind: gym.make_vec("AUVHeave-v0", num_envs=n, duration=1e4, max_episode_steps=10**9)
            for kind in ("random", "zero")}  # fmt: skip
    actions = {"random": np.random.default_rng(0).uniform(-1, 1, (steps, n, 6)).astype(np.float32),
               "zero": np.zeros((steps, n, 6), np.float32)}  # fmt: skip
    ratios, ends, zero = [], 0, 0.0
    for _ in range(rounds):
        elapsed, ends = dict.fromkeys(envs, 0.0), 0
        for venv in envs.values():
            venv.reset(seed=0)
        for k in range(steps):
            for kind, venv in envs.items():
                start = time.process_time()
                _, _, terminated, truncated, _ = venv.step(actions[kind][k])
                elapsed[kind] += time.process_time() - start if k >= warmup else 0.0
                ends += int(terminated.sum() + truncated.sum()) if kind == "random" else 0
        ratios.append(elapsed["zero"] / elapsed["random"])
        zero = n * (steps - warmup) / elapsed["zero"]
    return ratios, zero, ends


def physics_throughput(n=4096, calls=150, rounds=5):
    """Simulator.step at N = n, rkcg4, one step per call (as the envs call it), per-vehicle inputs held:
    vehicle-steps per CPU second and per wall second, best of ``rounds`` (scripts/bench_simulator.py's
    figure)."""
    from auv_gym import ODIN, Simulator, so3

    rng = np.random.default_rng(0)
    sim = Simulator(ODIN, dt=0.01, num_envs=n)
    sim.reset(R=so3.exp(rng.normal(size=(n, 3))), Omega=0.3 * rng.normal(size=(n, 3)))
    force, torque = 30 * rng.normal(size=(n, 3)), 5 * rng.normal(size=(n, 3))
    sim.step(force, torque)
    cpu, wall = 0.0, 0.0
    for _ in range(rounds):
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(calls):
            sim.step(force, torque)
        wall, cpu = max(wall, n * calls / (time.perf_counter() - t0)), max(cpu, n * calls / (time.process_time() - c0))
    return cpu, wall


def sb3_overhead(env_id, n=1024, steps=200, rounds=5):
    """CPU time per step of the SB3 VecEnv and of the native vector env, both N = n, with zero and
    with full-torque actions (as :func:`saturated_ratio`), measured in alternation (best of ``rounds``).
    Returns {(env, fill): seconds per step}, env "native" / "sb3", fill 0.0 / 1.0."""
    kw = dict(duration=60, max_episode_steps=1200)
    envs = {"native": gym.make_vec(env_id, num_envs=n, **kw), "sb3": AUVSB3VecEnv(env_id, n, **kw)}
    best = {}
    for _ in range(rounds):
        for fill in (0.0, 1.0):
            for name, venv in envs.items():
                if name == "sb3":
                    venv.seed(0)
                    venv.reset()
                else:
                    venv.reset(seed=0)
                actions = np.full((n, venv.action_space.shape[-1]), fill, np.float32)
                venv.step(actions)
                start = time.process_time()
                for _ in range(steps):
                    venv.step(actions)
                best[(name, fill)] = min(best.get((name, fill), np.inf), (time.process_time() - start) / steps)
    return best


def render_times(env_id, frames=600):
    """(first frame, mean, median) in seconds for ``render()`` in rgb_array mode: one episode from the
    thesis' initial errors under zero action, one step (not timed) before each frame. The first frame
    builds the figure; the mean includes the redraws of the background when the drifting vehicle
    leaves the views (the median leaves them out)."""
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0, options={"initial_error": "thesis"})
    action = np.zeros(env.action_space.shape, np.float32)
    t0 = time.perf_counter()
    env.render()
    first = time.perf_counter() - t0
    times = []
    for _ in range(frames):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
        t0 = time.perf_counter()
        env.render()
        times.append(time.perf_counter() - t0)
    env.close()
    return first, float(np.mean(times)), float(np.median(times))


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=["thrusters", "estimated"], help="print one line of the table")
    only = parser.parse_args().only
    if only is not None:
        print(f"CPU: {cpu_model()}, {os.cpu_count()} cores\n\n| measurement | value | target |\n|---|---|---|")
        (print_thruster_ratio if only == "thrusters" else print_estimated_ratio)()
        return
    per_step = single_step_times(("AUVHeave-v0", "Pendulum-v1"))
    auv, pendulum = per_step["AUVHeave-v0"], per_step["Pendulum-v1"]
    print(f"CPU: {cpu_model()}, {os.cpu_count()} cores; load {', '.join(f'{x:.2f}' for x in os.getloadavg())}\n")
    print("| measurement | value | target |\n|---|---|---|")
    print(f"| AUVHeave-v0 env.step (gym.make, 5 substeps of rkcg4) | {auv * 1e6:.1f} us | |")
    print(f"| Pendulum-v1 env.step (gym.make) | {pendulum * 1e6:.1f} us | |")
    print(f"| ratio AUVHeave / Pendulum (timed in turn, best of 5 x 10,000 steps) | {auv / pendulum:.2f}x | <= 1.2x |")
    for n, steps in ((1024, 60), (4096, 20)):
        native = vector_throughput(gym.make_vec("AUVHeave-v0", num_envs=n), steps)
        sync = vector_throughput(
            gym.make_vec("AUVHeave-v0", num_envs=n, vectorization_mode="sync"), max(2, steps // 20)
        )
        print(f"| native vector env, N = {n} | {native:,.0f} env-steps/s | |")
        print(f"| SyncVectorEnv of {n} single envs | {sync:,.0f} env-steps/s | |")
        # (no target: the single env's fused path moved this ratio's baseline, docs/performance.md)
        print(f"| speed-up, N = {n} | {native / sync:.0f}x | |")
    for n in (16, 256):
        print(f"| SB3 VecEnv, N = {n} | {sb3_throughput(n, 4096 // n * 10):,.0f} env-steps/s | |")
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    r = ocean_ratio()
    for what, label in (("stepping", "stepping"), ("episode", "a whole episode with its 1024 autoresets")):
        for clock in ("cpu", "wall"):
            nominal, ocean = r[("nominal", what, clock)], r[("ocean", what, clock)]
            target = ">= 0.70" if (what, clock) == ("stepping", "cpu") else ""
            print(
                f'| "ocean" / nominal, native vector env N = 1024, {label}, per {clock} second '
                f"(load {load}) | {ocean / nominal:.2f} ({ocean:,.0f} / {nominal:,.0f} env-steps/s) | {target} |"
            )
    print_thruster_ratio()
    print_estimated_ratio()
    for env_id in ("AUVAttitude-v0", "AUVSurvey-v0"):
        saturated, zero, ends = saturated_ratio(env_id)
        print(
            f"| full-torque / zero actions, {env_id} native vector env N = 1024, per cpu second ({ends:,} episode "
            f"ends in 300 steps) | {saturated / zero:.2f} ({saturated:,.0f} / {zero:,.0f} env-steps/s) | >= 0.50 |"
        )
    for n in (1024, 4096):
        load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
        ratios, zero, ends = exploration_ratio(n)
        print(
            f"| sustained random / zero actions, AUVHeave-v0 duration=1e4 native vector env N = {n}, per cpu second, "
            f"stepped in alternation ({ends:,} episode ends in 600 steps; load {load}) | "
            f"{min(ratios):.2f} to {max(ratios):.2f} over {len(ratios)} rounds (zero actions {zero:,.0f} env-steps/s) "
            "| >= 0.90 |"
        )
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    cpu, wall = physics_throughput()
    print(
        f"| physics, Simulator.step N = 4096 rkcg4, one step per call, per cpu / wall second (load {load}) | "
        f"{cpu:,.0f} / {wall:,.0f} vehicle-steps/s | >= 10,000,000 |"
    )
    per_step = sb3_overhead("AUVAttitude-v0")
    for fill, label in ((0.0, "zero actions"), (1.0, "full torque")):
        native, sb3 = per_step[("native", fill)], per_step[("sb3", fill)]
        print(
            f"| SB3 VecEnv step over the native vector env's, AUVAttitude-v0 N = 1024, {label}, per cpu second "
            f"| +{(sb3 - native) * 1e6:.0f} us ({sb3 * 1e6:.0f} / {native * 1e6:.0f} us per step) | |"
        )
    for env_id in ("AUVSurvey-v0", "AUVHeave-v0"):  # the two layouts: views stacked, side by side
        first, mean, median = render_times(env_id)
        value = f"{mean * 1e3:.1f} ms (median {median * 1e3:.1f} ms)"
        print(f"| {env_id} render() rgb_array 480x480, mean of 600 frames | {value} | <= 10 ms |")
        print(f"| {env_id} first frame (builds the figure) | {first * 1e3:.0f} ms | |")


if __name__ == "__main__":
    main()
