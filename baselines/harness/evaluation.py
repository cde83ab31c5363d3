"""Evaluation of policies on a fixed list of seeds: per-episode metrics and their aggregates.

Episodes run batched, one vehicle per seed, on the envs' own core, so the numbers are those a user
gets from ``gym.make`` with the same seeds. A policy is anything with the SB3 ``predict`` signature.
"""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding

from auv_gym.envs.registry import make_core
from auv_gym.trajectories import TEST_SET_SIZE

# Success: final errors under these tolerances (and no divergence).
SUCCESS_POSITION = 0.05  # m
SUCCESS_ATTITUDE = 0.05  # rad (2.9 deg)

METRICS = (
    "return", "rms_position_error", "final_position_error", "rms_attitude_error", "final_attitude_error",
    "control_energy", "peak_force", "peak_torque", "success", "terminated",
)  # fmt: skip
"""Per-episode metrics: errors in m / rad, control energy = integral of |phi|^2 + |tau|^2 (N^2 s + Nm^2 s),
peak |phi_i| (N) and |tau_i| (Nm) over the episode."""

DEFAULT_EVAL_SEEDS = tuple(range(1000, 1020))
"""The fixed evaluation seeds (20); training and tuning use other seeds."""


def run_episodes(policy, env: str, seeds, env_kwargs=None, initial_error="random", record=False,
                 split=None) -> dict:  # fmt: skip
    """Run one episode per seed (batched) and return per-episode metric arrays (and, with ``record``,
    the time series ``t``, ``position_error``, ``attitude_error``, ``force``, ``torque`` as (T, N, ...)).

    ``split`` (envs that draw their references, AUVTrack-v0): ``"train"`` (the default there: each
    seed draws a train reference, as ``reset(seed=seed)`` does) or ``"test"``: the seeds are then test
    episodes (0-99), each played as ``reset(options={"split": "test", "test_episode": seed})`` plays it.
    An episode ends at its termination or truncation (AUVTrack: its reference's end), else after the
    mission's steps."""
    seeds = [int(seed) for seed in seeds]
    core = make_core(env, len(seeds), **(env_kwargs or {}))
    n_steps = core.mission_steps
    # A ValueError for an unknown split, or a split on an env without one:
    episode = {} if split is None else core.parse_reset_options({"split": split})
    if split == "test" and not all(0 <= seed < TEST_SET_SIZE for seed in seeds):
        raise ValueError(f"seeds: on the test split they are test episodes in [0, {TEST_SET_SIZE}), got {seeds}")
    for i, seed in enumerate(seeds):
        core.rngs[i], _ = seeding.np_random(seed)
        if split == "test":  # the core gives vehicle i test episode (test_episode + i): this one plays `seed`
            episode["test_episode"] = (seed - i) % TEST_SET_SIZE
        core.reset_one(i, initial_error, **episode)
    n, dt = len(seeds), core.control_dt
    alive = np.ones(n, dtype=bool)
    totals = {k: np.zeros(n) for k in ("return", "sq_pos", "sq_att", "energy", "steps", "peak_f", "peak_t")}
    terminated = np.zeros(n, dtype=bool)
    final = core.err.copy()
    state, starts = None, np.ones(n, dtype=bool)
    series = {"t": [], "position_error": [], "attitude_error": [], "force": [], "torque": []}
    for _ in range(n_steps):
        actions, state = policy.predict(core.obs.copy(), state=state, episode_start=starts, deterministic=True)
        starts = np.zeros(n, dtype=bool)
        rewards, reasons, truncated = core.step(np.asarray(actions).reshape(n, core.action_dim))
        m = alive
        totals["return"][m] += rewards[m]
        totals["sq_pos"][m] += core.err[m, 0] ** 2
        totals["sq_att"][m] += core.err[m, 1] ** 2
        totals["energy"][m] += (np.sum(core.force[m] ** 2, axis=1) + np.sum(core.torque[m] ** 2, axis=1)) * dt
        totals["steps"][m] += 1
        totals["peak_f"][m] = np.maximum(totals["peak_f"][m], np.abs(core.force[m]).max(axis=1))
        totals["peak_t"][m] = np.maximum(totals["peak_t"][m], np.abs(core.torque[m]).max(axis=1))
        final[m] = core.err[m]
        if record:
            series["t"].append(core.t.copy())
            for key, value in (("position_error", core.err[:, 0]), ("attitude_error", core.err[:, 1]),
                               ("force", core.force), ("torque", core.torque)):  # fmt: skip
                series[key].append(np.where(alive[:, None] if value.ndim == 2 else alive, value, np.nan))
        newly = alive & (reasons > 0)
        terminated |= newly
        alive &= ~newly & ~truncated
        if not alive.any():
            break
    steps = np.maximum(totals["steps"], 1)
    out = {
        "seed": np.array(seeds),
        "return": totals["return"],
        "rms_position_error": np.sqrt(totals["sq_pos"] / steps),
        "final_position_error": final[:, 0],
        "rms_attitude_error": np.sqrt(totals["sq_att"] / steps),
        "final_attitude_error": final[:, 1],
        "control_energy": totals["energy"],
        "peak_force": totals["peak_f"],
        "peak_torque": totals["peak_t"],
        "terminated": terminated.astype(float),
    }
    position_ok = out["final_position_error"] < SUCCESS_POSITION if not core.attitude_only else True
    out["success"] = (position_ok & (out["final_attitude_error"] < SUCCESS_ATTITUDE) & ~terminated).astype(float)
    if record:  # padded with NaN to the full episode length, so runs of different lengths stack
        out["series"] = {}
        for key, values in series.items():
            a = np.array(values, dtype=float)
            if key == "t":
                a = np.broadcast_to((np.arange(n_steps) + 1.0)[:, None] * dt, (n_steps, n)).copy()
            else:
                pad = np.full((n_steps - a.shape[0],) + a.shape[1:], np.nan)
                a = np.concatenate([a, pad]) if pad.size else a
            out["series"][key] = a
    return out


def cvar(values, fraction=0.1, worst="high") -> float:
    """Mean of the worst ``fraction`` of values (the highest errors, or the lowest returns)."""
    v = np.sort(np.asarray(values, dtype=float))
    k = max(1, int(np.ceil(fraction * v.size)))
    return float(v[-k:].mean() if worst == "high" else v[:k].mean())


def aggregate(episodes: dict) -> dict:
    """Mean, std and worst-10% mean (CVaR) of each metric; success rate."""
    out = {}
    for key in METRICS:
        v = np.asarray(episodes[key], dtype=float)
        if key in ("success", "terminated"):
            out[f"{key}_rate"] = float(v.mean())
            continue
        out[key] = {
            "mean": float(v.mean()),
            "std": float(v.std()),
            "cvar10": cvar(v, worst="low" if key == "return" else "high"),
        }
    out["episodes"] = int(len(episodes["seed"]))
    return out
