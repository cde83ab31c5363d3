"""Evaluation of policies on a fixed list of seeds: per-episode metrics and their aggregates.

Episodes run batched, one vehicle per seed, on the envs' own core, so the numbers are those a user
gets from ``gym.make`` with the same seeds. A policy is anything with the SB3 ``predict`` signature.

:data:`METRICS` is the one table of the metrics' names, units and definitions: ``auv-gym evaluate``'s
printout and JSON and ``auv-gym compare``'s table and JSON all take theirs from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium.utils import seeding

from auv_gym.envs.registry import env_entry, make_core
from auv_gym.trajectories import TEST_SET_SIZE
from auv_gym.validation import positive_int, positive_number

# Success: final errors under these tolerances (and no divergence).
SUCCESS_POSITION = 0.05  # m
SUCCESS_ATTITUDE = 0.05  # rad (2.9 deg)


@dataclass(frozen=True)
class WindowCriterion:
    """The ``success_window`` criterion of a mission: over the final ``window`` fraction of the episode's
    control steps, every step's position error below ``position`` (m) and attitude error below
    ``attitude`` (rad), and no divergence; on an attitude-only plant the attitude alone.

    The reasoning (docs/statistics.md, "judgement" throughout: the thesis states no tolerance): the thesis
    judges each mission by where the vehicle ends and by the errors' decay (Mission 1: "the final position
    of the vehicle matches well with its desired state"; Mission 3: the -20 deg pitch held, "the errors in
    roll and yaw also show an asymptotic decrease"), with position and attitude both part of the mission
    (Mission 3's pitch points a camera at the seabed). 0.1 m is the reward's own position scale (its tanh
    term reaches 76 % of its weight there); 0.05 rad moves a point 2 m from the vehicle (the missions' legs
    are 2-5 m) by 0.1 m, so both tolerances bound the same displacement. A window of 10 % of the episode
    (0.8 s on heave, 3 s on surge, 4.7 s on survey, 6 s on the 60 s attitude benchmark) rules out crossing
    the target at the last step and leaves the initial transient out. The same values serve every mission:
    in the nominal world the tuned controllers meet them on all 20 evaluation seeds of all four missions
    (measured, docs/statistics.md).
    """

    position: float = 0.1
    attitude: float = 0.05
    window: float = 0.1

    def __post_init__(self):
        for name in ("position", "attitude"):
            positive_number(getattr(self, name), f"WindowCriterion.{name}", "m" if name == "position" else "rad")
        if not 0 < self.window <= 1:
            raise ValueError(f"WindowCriterion.window must be a fraction of the episode in (0, 1], got {self.window!r}")

    def window_steps(self, steps):
        """The window's length in control steps of episodes of ``steps`` control steps (at least one)."""
        steps = np.asarray(steps, dtype=float)
        return np.maximum(1, np.ceil(np.round(self.window * steps, 9))).astype(int)


SUCCESS_WINDOW = {name: WindowCriterion() for name in ("attitude", "heave", "surge", "survey")}
"""The :class:`WindowCriterion` of each thesis mission (by mission name), one value for all four (see its
docstring)."""
DEFAULT_SUCCESS_WINDOW = WindowCriterion()
"""The criterion of an env without an entry in :data:`SUCCESS_WINDOW` (AUVTrack-v0, the almost-global tasks)."""


def success_criterion(env: str) -> WindowCriterion:
    """The :class:`WindowCriterion` of ``env`` (an env id or a mission name)."""
    return SUCCESS_WINDOW.get(env_entry(env).mission, DEFAULT_SUCCESS_WINDOW)


@dataclass(frozen=True)
class Metric:
    """One per-episode metric.

    ``key``: its name in :func:`run_episodes`' output and :func:`aggregate`'s summary (``{key}_rate`` for
    a rate); ``name`` and ``unit``: as printed and tabled (``unit`` is that of the stored value, SI; a
    rate is stored as a fraction and shown in %); ``fmt``: the format of its printed values;
    ``higher_is_better``: which tail is the worst 10% (CVaR); ``rate``: a 0/1 per-episode flag,
    summarised by its mean.
    """

    key: str
    name: str
    unit: str
    definition: str
    fmt: str = ".3g"
    higher_is_better: bool = False
    rate: bool = False

    @property
    def heading(self) -> str:
        """``name (unit)``, the unit as shown (% for a rate)."""
        unit = "%" if self.rate else self.unit
        return f"{self.name} ({unit})" if unit else self.name

    @property
    def summary_key(self) -> str:
        """Its key in :func:`aggregate`'s summary."""
        return f"{self.key}_rate" if self.rate else self.key

    def format(self, value: float) -> str:
        """``value`` (as stored: SI, or a fraction for a rate) as shown."""
        return f"{100 * value:.0f}" if self.rate else f"{value:{self.fmt}}"


_W = DEFAULT_SUCCESS_WINDOW  # (every thesis mission's criterion too)
METRICS = (
    Metric("return", "return", "", "sum of the env's rewards over the episode", ".2f", higher_is_better=True),
    Metric("rms_position_error", "RMS position error", "m",
           "root mean square over the control steps of |x| = |b - b_r| (docs/model.md)"),
    Metric("final_position_error", "final position error", "m", "|x| at the episode's last step"),
    Metric("rms_attitude_error", "RMS attitude error", "rad",
           "root mean square over the control steps of the rotation angle |log(Q)| of Q = R_r^T R (docs/model.md)"),
    Metric("final_attitude_error", "final attitude error", "rad", "the rotation angle at the episode's last step"),
    Metric("window_position_error", "final-window position error", "m",
           f"largest |x| over the episode's final window (its last {100 * _W.window:g} % of control steps)"),
    Metric("window_attitude_error", "final-window attitude error", "rad",
           f"largest rotation angle over the episode's final window (its last {100 * _W.window:g} % of control steps)"),
    Metric("control_energy", "control energy", "N^2 s",
           "integral over the episode of |phi|^2 + |tau|^2 (torque terms in (Nm)^2 s, summed with the force's)",
           ".0f"),
    Metric("peak_force", "peak force", "N", "largest |phi_i| over the episode and the three axes", ".1f"),
    Metric("peak_torque", "peak torque", "Nm", "largest |tau_i| over the episode and the three axes", ".1f"),
    Metric("success", "success", "",
           f"final position error < {SUCCESS_POSITION} m and attitude error < {SUCCESS_ATTITUDE} rad "
           "(attitude only on attitude missions), without divergence", higher_is_better=True, rate=True),
    Metric("success_window", "success over the final window", "",
           f"at every control step of the final window, position error < {_W.position:g} m and attitude error < "
           f"{_W.attitude:g} rad (attitude only on attitude missions), without divergence (success_criterion)",
           higher_is_better=True, rate=True),
    Metric("terminated", "diverged", "", "ended early by a divergence termination", rate=True),
)  # fmt: skip
"""The per-episode metrics, in table order (see :class:`Metric`)."""

METRIC_BY_KEY = {m.key: m for m in METRICS}
""":data:`METRICS` by key."""

DEFAULT_EVAL_SEEDS = tuple(range(1000, 1020))
"""The fixed evaluation seeds (20); training and tuning use other seeds."""


def evaluation_seeds(env: str, split: str = "train", first: int | None = None,
                     episodes: int = 20) -> tuple[str | None, list[int]]:  # fmt: skip
    """The ``split`` as :func:`run_episodes` takes it on ``env`` (None on a thesis env, which has no split)
    and the episodes' seeds ``first .. first + episodes - 1``: from 1000 by default, or on the ``"test"``
    split the test episodes from 0 (``auv-gym evaluate`` and ``compare``'s ``--split``, ``--seed``,
    ``--episodes``). ``ValueError`` naming the argument, before any episode runs, for ``--split test`` on an
    env without a test set or seeds outside it.

    Returns:
        ``(split or None, seeds)``."""
    has_split = env_entry(env).mission is None  # the envs that draw their references (AUVTrack-v0)
    if split == "test" and not has_split:
        raise ValueError(f"--split test: {env} tracks one fixed mission and has no test set; "
                         "only AUVTrack-v0 has one")  # fmt: skip
    if first is None:
        first = 0 if split == "test" else 1000
    seeds = list(range(first, first + positive_int(episodes, "--episodes")))
    if split == "test":
        _check_test_episodes(seeds, "--seed/--episodes")
    return (split if has_split else None), seeds


def _check_test_episodes(seeds: list[int], name: str) -> None:
    """``ValueError`` naming ``name`` unless every seed names an episode of the fixed test set."""
    outside = [seed for seed in seeds if not 0 <= seed < TEST_SET_SIZE]
    if outside:
        raise ValueError(f"{name}: on the test split they are test episodes in [0, {TEST_SET_SIZE}), got {outside}")


def start_episodes(env: str, seeds, env_kwargs=None, initial_error="random", split=None):
    """The batched core of :func:`run_episodes`, each vehicle reset as that episode starts (its seed's
    draws: initial error, reference, disturbances); what a study reads of an evaluation's episodes without
    flying them (``core.dist.reports``: e.g. which thruster fails)."""
    seeds = [int(seed) for seed in seeds]
    core = make_core(env, len(seeds), **(env_kwargs or {}))
    # A ValueError for an unknown split, or a split on an env without one:
    episode = {} if split is None else core.parse_reset_options({"split": split})
    if split == "test":
        _check_test_episodes(seeds, "seeds")
    for i, seed in enumerate(seeds):
        core.rngs[i], _ = seeding.np_random(seed)
        if split == "test":  # the core gives vehicle i test episode (test_episode + i): this one plays `seed`
            episode["test_episode"] = (seed - i) % TEST_SET_SIZE
        core.reset_one(i, initial_error, **episode)
    return core


def run_episodes(policy, env: str, seeds, env_kwargs=None, initial_error="random", record=False,
                 split=None) -> dict:  # fmt: skip
    """Run one episode per seed (batched) and return per-episode metric arrays, with ``seed`` and ``steps``
    (each episode's length in control steps) beside them (and, with ``record``,
    the time series ``t``, ``position_error``, ``attitude_error``, ``force``, ``torque`` as (T, N, ...)).

    ``split`` (envs that draw their references, AUVTrack-v0): ``"train"`` (the default there: each
    seed draws a train reference, as ``reset(seed=seed)`` does) or ``"test"``: the seeds are then test
    episodes (0-99), each played as ``reset(options={"split": "test", "test_episode": seed})`` plays it.
    An episode ends at its termination or truncation (AUVTrack: its reference's end), else after the
    mission's steps."""
    seeds = [int(seed) for seed in seeds]
    core = start_episodes(env, seeds, env_kwargs, initial_error, split)
    n_steps = core.mission_steps
    n, dt = len(seeds), core.control_dt
    alive = np.ones(n, dtype=bool)
    totals = {k: np.zeros(n) for k in ("return", "sq_pos", "sq_att", "energy", "steps", "peak_f", "peak_t")}
    terminated = np.zeros(n, dtype=bool)
    final = core.err.copy()
    state, starts = None, np.ones(n, dtype=bool)
    series = {"t": [], "position_error": [], "attitude_error": [], "force": [], "torque": []}
    diagnostics = []  # (alive, per-vehicle report) of each step, for policies that report (the NMPC)
    errors = []  # each step's true (|x|, |log Q|) of the vehicles alive at its start, for the final window
    for _ in range(n_steps):
        actions, state = policy.predict(core.obs.copy(), state=state, episode_start=starts, deterministic=True)
        if hasattr(policy, "step_report"):
            diagnostics.append((alive.copy(), policy.step_report()))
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
        errors.append(np.where(m[:, None], core.err[:, :2], np.nan))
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
        "steps": totals["steps"].copy(),
    }
    position_ok = out["final_position_error"] < SUCCESS_POSITION if not core.attitude_only else True
    out["success"] = (position_ok & (out["final_attitude_error"] < SUCCESS_ATTITUDE) & ~terminated).astype(float)
    criterion = success_criterion(env)
    out.update(window_metrics(np.array(errors), totals["steps"], terminated, criterion, core.attitude_only))
    if diagnostics:  # per-episode counts and times over each episode's own steps (e.g. nmpc_fallbacks)
        out.update(policy.episode_statistics(diagnostics))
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


def window_metrics(errors, steps, terminated, criterion: WindowCriterion, attitude_only: bool) -> dict:
    """The final-window metrics of episodes from their per-step errors ``errors`` (T, N, 2: |x|, |log Q|
    of each control step; rows past an episode's end are not read), their lengths ``steps`` (N,) in
    control steps and divergence flags ``terminated`` (N,): ``window_position_error`` and
    ``window_attitude_error`` (the largest over each episode's last ``criterion.window`` fraction of its
    own steps) and ``success_window`` (1.0 where both are below the criterion's tolerances, or the
    attitude alone on an attitude-only plant, and the episode did not diverge)."""
    errors = np.asarray(errors, dtype=float)
    steps = np.asarray(steps).astype(int)
    n = steps.shape[0]
    worst = np.zeros((n, 2))
    for i, (length, width) in enumerate(zip(steps, criterion.window_steps(steps), strict=True)):
        if length > 0:
            worst[i] = errors[length - width : length, i].max(axis=0)
    position_ok = True if attitude_only else worst[:, 0] < criterion.position
    ok = position_ok & (worst[:, 1] < criterion.attitude) & ~np.asarray(terminated, dtype=bool) & (steps > 0)
    return {"window_position_error": worst[:, 0], "window_attitude_error": worst[:, 1],
            "success_window": ok.astype(float)}  # fmt: skip


def cvar(values, fraction=0.1, worst="high") -> float:
    """Mean of the worst ``fraction`` of values (the highest errors, or the lowest returns)."""
    v = np.sort(np.asarray(values, dtype=float))
    k = max(1, int(np.ceil(fraction * v.size)))
    return float(v[-k:].mean() if worst == "high" else v[:k].mean())


def aggregate(episodes: dict) -> dict:
    """The summary of per-episode metrics: for each metric of :data:`METRICS`, ``{"mean", "std",
    "cvar10"}`` (cvar10: the mean of the worst 10% of episodes), or for a rate ``{key}_rate`` (a
    fraction); and ``episodes``, their number."""
    out = {}
    for m in METRICS:
        v = np.asarray(episodes[m.key], dtype=float)
        if m.rate:
            out[m.summary_key] = float(v.mean())
            continue
        out[m.key] = {
            "mean": float(v.mean()),
            "std": float(v.std()),
            "cvar10": cvar(v, worst="low" if m.higher_is_better else "high"),
        }
    out["episodes"] = int(len(episodes["seed"]))
    return out


def metric_definitions() -> dict:
    """The metrics' definitions for a results JSON: ``{key: {"name", "unit", "definition", "summary"}}``
    (``summary``: the metric's key in the summary; a rate's ``unit`` is ``"fraction"``)."""
    return {m.key: {"name": m.name, "unit": "fraction" if m.rate else m.unit, "definition": m.definition,
                    "summary": m.summary_key} for m in METRICS}  # fmt: skip


def summary_lines(summary: dict) -> list[str]:
    """The summary as ``auv-gym evaluate`` prints it: a line per metric, its heading and, in its
    unit, mean ± std and the worst-10% mean (a rate: its percentage)."""
    width = max(len(m.heading) for m in METRICS)
    lines = []
    for m in METRICS:
        if m.rate:
            lines.append(f"  {m.heading:{width}s}  {m.format(summary[m.summary_key])}")
        else:
            s = summary[m.key]
            lines.append(f"  {m.heading:{width}s}  {m.format(s['mean'])} ± {m.format(s['std'])}"
                         f"   worst 10%: {m.format(s['cvar10'])}")  # fmt: skip
    return lines
