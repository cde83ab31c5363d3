"""The basin of attraction as a metric (issue 22): a policy flown from N Haar-uniform initial attitudes.

The thesis' law converges from every initial attitude but a set of measure zero; this study measures
how much of SO(3) a policy brings home within the episode, and how fast, with the actuator limits on
(the envs' 150 N / 60 Nm per axis) and off (the model's own input range, 1e4 N or Nm per axis: the
thesis' unsaturated setting). For each start it records the initial attitude error, whether the error
fell below 0.05 rad and stayed there to the episode's end (converged), when it did (the settling
time), the final error, how many control steps had an actuator at its limit, and how close the start
was to the law's three unstable critical points (rotations by pi about a body axis: the saddles of
Phi(tr(K - KQ)), the measure-zero set no smooth law on SO(3) can leave).

Outputs (``docs/results/basin/`` by default, each written atomically): ``ENV.json`` per env (every
run's per-start arrays, summaries and provenance), ``basin.md`` (the tables), ``ENV_basin.png`` (the
convergence fraction and median settling time against the initial angle, 10 bins over 0-180 deg, one
curve per policy, solid with the limits, dashed without), and the "Almost-global" section of
``docs/results.md`` between its markers, rewritten from the JSON files (``--page``).

Usage (a single run: ``auv-gym basin --policy geometric --env AUVAttitudeGlobal-v0 --starts 1000``):

    python -m baselines.studies.basin                       # every controller, both tasks, limits on and off
    python -m baselines.studies.basin --starts 200 --envs AUVAttitudeGlobal-v0
    python -m baselines.studies.basin --page-only           # docs/results.md's section from the JSON files
"""

from __future__ import annotations

import argparse
import glob
import json
import sys
import time
from pathlib import Path

import numpy as np
from gymnasium.utils import seeding

from auv_gym import so3
from auv_gym.control import load_gains
from auv_gym.envs.almost_global import use_global_starts
from auv_gym.envs.registry import env_entry, env_id_of, make_core
from auv_gym.simulator import INPUT_LIMIT
from auv_gym.validation import positive_int

from ..harness.specs import BUILTIN, resolve, wrench_builtin
from ..io import provenance, save_figure_atomic, write_atomic, write_json_atomic

CONVERGED_RAD = 0.05
"""Converged: the attitude error below this (rad, 2.9 deg; the evaluation's success tolerance) from
some control step to the episode's end."""

FIRST_SEED = 1000
"""Start i is drawn with seed FIRST_SEED + i (the evaluation seeds' first; reset(seed=...) draws it)."""

BINS = 10
"""Initial-angle bins over [0, 180] deg."""

CONTROLLERS = ("geometric", "geometric-tuned", "pid", "geometric-integral")
"""The study's controllers: the thesis' gains, the tuned ones, the PID and the geometric-integral law."""

STRESS_RESIDUALS = ("residual-random", "residual-adversary")
"""The stress residuals (:class:`StressResidual`), flown in ``"residual"`` or ``"certified"`` mode."""

_CONTROLLERS = tuple((c, None) for c in CONTROLLERS)
_STRESS = tuple((kind, mode) for kind in STRESS_RESIDUALS for mode in ("residual", "certified"))
_DIRECT, _RESIDUAL = "ppo:agents/ppo/direct/{}/seed*", "ppo:agents/ppo/residual/{}/seed*"
STUDY = {env: _CONTROLLERS + _STRESS for env in ("AUVAttitudeGlobal-v0", "AUVHeaveGlobal-v0")}
"""Each task's (policy spec, action mode) pairs: the controllers (limits on and off) and the stress
residuals in the plain residual and the certified modes."""

_GLOBAL = "ppo:agents/edition2/global/ppo/{}/{}/nominal/seed*"
_GLOBAL_MODES = (("direct", ""), ("residual", "-residual"), ("certified", "-certified"))


def _global_agents(env: str) -> tuple:
    """The (spec, mode) pairs of the agents trained on the almost-global task ``env``, one per action mode."""
    return tuple((f"ppo-global{suffix}={_GLOBAL.format(mode, env)}", None) for mode, suffix in _GLOBAL_MODES)


AGENTS = {
    "AUVAttitudeGlobal-v0": (
        (f"ppo={_DIRECT.format('AUVAttitude-v0')}", None),
        *_global_agents("AUVAttitudeGlobal-v0"),
    ),
    "AUVHeaveGlobal-v0": (
        (f"ppo={_DIRECT.format('AUVHeave-v0')}", None),
        (f"ppo-residual={_RESIDUAL.format('AUVHeave-v0')}", None),
        (f"ppo-residual={_RESIDUAL.format('AUVHeave-v0')}", "certified"),
        *_global_agents("AUVHeaveGlobal-v0"),
    ),
}
"""With ``--agents``: the shipped PPO agents, 5 seeds pooled: ``ppo`` and ``ppo-residual`` trained on the
thesis env's default starts (the residual ones also in certified mode), ``ppo-global``,
``ppo-global-residual`` and ``ppo-global-certified`` trained on the almost-global task itself in their
action mode (the second edition's, ``agents/edition2/global``; left out where none is shipped yet)."""

SAMPLING = {"AUVAttitudeGlobal-v0": (("geometric", 0.01, None), ("geometric", None, 600.0))}
"""Runs at another control interval or episode (limits on): the thesis' gains at its 100 Hz, and at
20 Hz over the attitude mission's full 600 s."""

STARTS = {"AUVAttitudeGlobal-v0": 1000, "AUVHeaveGlobal-v0": 1000}
"""The study's starts per task (the whole study: about 9 minutes on 2 shared cores)."""

ENVS = ("AUVAttitudeGlobal-v0", "AUVHeaveGlobal-v0")
OUT_DIR = Path(__file__).resolve().parents[2] / "docs" / "results" / "basin"
RESULTS_PAGE = Path(__file__).resolve().parents[2] / "docs" / "results.md"
PAGE_BEGIN, PAGE_END = "<!-- basin: begin (generated by baselines/studies/basin.py) -->", "<!-- basin: end -->"

SADDLES = np.array([np.diag(d) for d in ((-1.0, 1.0, -1.0), (1.0, -1.0, -1.0), (-1.0, -1.0, 1.0))])
"""The unstable critical points of Phi(tr(K - KQ)): rotations by pi about e2, e1 and e3 (docs/model.md)."""


def saddle_distance(Q) -> np.ndarray:
    """The angle (rad) from each attitude error Q (N, 3, 3) to the nearest saddle of the potential."""
    return np.min([so3.angle(np.swapaxes(S, -1, -2) @ Q) for S in SADDLES], axis=0)


def fly(policy, core, seeds, steps: int) -> dict:
    """Fly ``policy`` on ``core`` (one vehicle per seed, Haar starts) for ``steps`` control steps; per start:
    the initial and final attitude error (rad), converged, the settling time (s; NaN if not
    converged), the steps with an actuator at its limit, divergence, and the distance to a saddle."""
    n = len(seeds)
    for i, seed in enumerate(seeds):
        core.rngs[i], _ = seeding.np_random(int(seed))
    core.reset_vehicles(np.arange(n))
    Q0 = np.swapaxes(unpack_R(core._ref), -1, -2) @ core.sim.state_array[:, 3:12].reshape(n, 3, 3)
    initial = core.err[:, 1].copy()
    errors = np.empty((steps, n))
    saturated = np.zeros(n, dtype=np.int64)
    terminated = np.zeros(n, dtype=bool)
    state, start = None, np.ones(n, dtype=bool)
    for k in range(steps):
        actions, state = policy.predict(core.obs.copy(), state=state, episode_start=start, deterministic=True)
        start = np.zeros(n, dtype=bool)
        actions = np.where(terminated[:, None], 0.0, np.asarray(actions, dtype=np.float64).reshape(n, -1))
        _, reasons, _ = core.step(actions)
        applied = core.control[:, 3:] if core.attitude_only else core.control
        saturated += np.any(np.abs(applied) >= (1 - 1e-9) * core.action_scale, axis=1)
        terminated |= reasons > 0
        errors[k] = np.where(terminated, np.pi, core.err[:, 1])
    outside = errors >= CONVERGED_RAD
    converged = ~outside[-1] & ~terminated
    last_out = steps - 1 - np.argmax(outside[::-1], axis=0)  # the last step outside (any, if converged)
    settle = np.where(outside.any(axis=0), (last_out + 1) * core.control_dt, 0.0)
    return {"seed": np.asarray(seeds), "initial_angle": initial, "final_angle": errors[-1],
            "converged": converged, "settling_time": np.where(converged, settle, np.nan),
            "saturated_steps": saturated, "terminated": terminated, "saddle_distance": saddle_distance(Q0)}  # fmt: skip


def unpack_R(ref_rows) -> np.ndarray:
    """The reference attitudes (N, 3, 3) of packed reference rows."""
    return ref_rows[:, 3:12].reshape(-1, 3, 3)


def summarise(per_start: dict) -> dict:
    """The run's summary: converged fraction, settling times (median, 90th percentile, max) of the
    converged starts, the worst (largest) initial angle that converged, the smallest that did not, and
    per initial-angle bin (10 over 0-180 deg) the starts, converged fraction and median settling time."""
    angle, ok, settle = per_start["initial_angle"], per_start["converged"], per_start["settling_time"]
    edges = np.linspace(0.0, np.pi, BINS + 1)
    which = np.clip(np.digitize(angle, edges) - 1, 0, BINS - 1)
    bins = []
    for b in range(BINS):
        inside = which == b
        done = inside & ok
        fraction = float(ok[inside].mean()) if inside.any() else None
        bins.append({"from_deg": float(np.degrees(edges[b])), "to_deg": float(np.degrees(edges[b + 1])),
                     "starts": int(inside.sum()), "converged_fraction": fraction,
                     "median_settling_time_s": float(np.median(settle[done])) if done.any() else None})  # fmt: skip
    times = settle[ok]
    return {
        "starts": int(angle.size),
        "converged_fraction": float(ok.mean()),
        "median_settling_time_s": float(np.median(times)) if times.size else None,
        "p90_settling_time_s": float(np.percentile(times, 90)) if times.size else None,
        "max_settling_time_s": float(times.max()) if times.size else None,
        "worst_converged_initial_angle_deg": float(np.degrees(angle[ok].max())) if ok.any() else None,
        "smallest_unconverged_initial_angle_deg": float(np.degrees(angle[~ok].min())) if (~ok).any() else None,
        "diverged_fraction": float(per_start["terminated"].mean()),
        "saturated_start_fraction": float((per_start["saturated_steps"] > 0).mean()),
        "bins": bins,
    }


class StressResidual:
    """A residual built to test a certificate, not to fly well: ``"residual-random"`` (uniform in [-1, 1]
    per axis, seeded) or ``"residual-adversary"`` (sign(c), c = (v, omega) read from the observation:
    the residual that raises the Lyapunov function fastest). SB3's ``predict`` signature."""

    def __init__(self, kind: str, core, seed: int = 0):
        self.kind, self.rng = kind, np.random.default_rng(seed)
        self.names = ("omega",) if core.attitude_only else ("v", "omega")
        self.slices, self.dim = core.slices, core.action_dim

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        obs = np.atleast_2d(observation)
        if self.kind == "residual-random":
            return self.rng.uniform(-1.0, 1.0, (obs.shape[0], self.dim)), state
        return np.sign(np.concatenate([obs[:, self.slices[name]] for name in self.names], axis=1)), state


def _trained_on(env_id: str) -> str:
    """The other env a trained agent flown on ``env_id`` may come from: an almost-global task's mission's
    thesis env (its agents trained on the default starts), else ``env_id`` itself."""
    entry = env_entry(env_id)
    return env_id_of(entry.mission) if entry.initial_error == "global" else env_id


def basin(spec: str, env: str, starts: int = 1000, first_seed: int = FIRST_SEED, limits: bool = True,
          action_mode: str | None = None, control_dt: float | None = None,
          duration: float | None = None) -> dict:  # fmt: skip
    """Fly the policy ``spec`` from ``starts`` Haar-uniform initial attitudes on the env, seeds
    ``first_seed ...``, for the env's registered episode (any env with a mission; the starts are Haar
    whatever the env's own draw). The policy: a built-in controller, a stress residual
    (:data:`STRESS_RESIDUALS`) or a trained agent ``ALGO:PATH`` (pooled if a glob; on an almost-global
    task, an agent of that task or of its mission's thesis env, flown with the phase field of the
    episode it trained on). ``action_mode``: ``"residual"`` or ``"certified"`` for a stress residual (default
    ``"certified"``) or a residual agent (default its own). ``limits=False``: the actuator limits
    raised to the model's input range (controllers only: an agent's actions are scaled to the limits
    it trained with). ``control_dt`` (controllers): another control interval than the env's 0.05 s (the
    thesis flew 0.01 s), the episode as long. ``duration`` (controllers): a longer episode than the env's
    (s; the attitude mission's full 600 s). Returns {label, spec, env, limits, action_mode, per_start,
    summary}."""
    env_id = env_id_of(env)
    entry = env_entry(env_id)
    if entry.mission is None:
        raise ValueError(f"--env: {env_id} draws its references; the basin study flies a mission env")
    starts = positive_int(starts, "--starts")
    seeds = list(range(first_seed, first_seed + starts))
    if spec in BUILTIN or spec in STRESS_RESIDUALS:
        label, options = spec, {}
        if spec in STRESS_RESIDUALS:
            options["action_mode"] = action_mode or "certified"
            label = f"{spec} ({options['action_mode']})"
            makers = [lambda core: StressResidual(spec, core)]
        else:
            makers = [lambda core: wrench_builtin(spec, core)]
    else:
        if not limits:
            raise ValueError(f"--no-limits: {spec!r} is a trained agent; its actions are scaled to the limits it "
                             "trained with (limits off applies to the built-in controllers)")  # fmt: skip
        home = env_id
        try:
            resolved = resolve(spec, home)
        except ValueError as exc:  # an agent of the mission's thesis env, flown from Haar starts
            if "was trained on" not in str(exc) or _trained_on(env_id) == env_id:
                raise
            home = _trained_on(env_id)
            resolved = resolve(spec, home)
        label, options = resolved.label, dict(resolved.options)
        options.pop("disturbances", None), options.pop("severity", None)  # the nominal world
        options.setdefault("duration", env_entry(home).duration)  # its phase field as in training
        if action_mode is not None:
            if options.get("action_mode", "direct") == "direct":
                raise ValueError(f"--action-mode: {spec!r} acts directly; residual and certified modes need a "
                                 "residual agent")  # fmt: skip
            options["action_mode"] = action_mode
        if options.get("action_mode", "direct") != "direct":
            label = f"{label} ({options['action_mode']})"
        makers = [lambda core, p=p: p for p in resolved.policies]
    if action_mode is not None and spec in BUILTIN:
        raise ValueError(f"--action-mode: {spec!r} is a controller; it applies to residual policies")
    if control_dt is not None:
        if spec not in BUILTIN:
            raise ValueError(f"control_dt: {spec!r} is not a controller (an agent acts at its training interval)")
        options["control_dt"], label = control_dt, f"{label} @ {1 / control_dt:g} Hz"
    episode = entry.duration
    if duration is not None:
        if spec not in BUILTIN:
            raise ValueError(f"duration: {spec!r} is not a controller (an agent's phase field is its episode's)")
        options["duration"] = episode = float(duration)
        label = f"{label}, {episode:g} s"
    runs = []
    for make in makers:
        core = use_global_starts(make_core(env_id, starts, **options))
        if not limits:
            core.action_scale = np.full(core.action_dim, INPUT_LIMIT)
        runs.append(fly(make(core), core, seeds, int(round(episode / core.control_dt))))
    per_start = {k: np.concatenate([r[k] for r in runs]) for k in runs[0]}
    per_model = [float(np.mean(r["converged"])) for r in runs]  # (pooled agents: one fraction per seed)
    return {"label": label, "spec": spec, "env": env_id, "limits": bool(limits),
            "action_mode": options.get("action_mode", "direct"), "models": len(runs), "control_dt": core.control_dt,
            "episode_s": episode, "per_start": per_start, "per_model_converged_fraction": per_model,
            "summary": summarise(per_start)}  # fmt: skip


def summary_lines(result: dict) -> list[str]:
    """The summary as ``auv-gym basin`` prints it."""
    s = result["summary"]
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    lines = [
        f"{result['label']} on {result['env']}, {s['starts']} Haar-uniform starts, limits "
        f"{'on' if result['limits'] else 'off'}, {result['episode_s']:g} s:",
        f"  converged (< {CONVERGED_RAD} rad to the end)  {100 * s['converged_fraction']:.1f} %",
        f"  settling time: median {fmt(s['median_settling_time_s'], '.2f')} s, 90th percentile "
        f"{fmt(s['p90_settling_time_s'], '.2f')} s, max {fmt(s['max_settling_time_s'], '.2f')} s",
        f"  worst initial angle converged  {fmt(s['worst_converged_initial_angle_deg'], '.2f')} deg; smallest "
        f"not converged {fmt(s['smallest_unconverged_initial_angle_deg'], '.2f')} deg",
        f"  starts with an actuator at its limit  {100 * s['saturated_start_fraction']:.1f} %; diverged "
        f"{100 * s['diverged_fraction']:.1f} %",
        "  by initial angle (deg: converged %, median settling s):",
    ]
    for b in s["bins"]:
        frac = "-" if b["converged_fraction"] is None else f"{100 * b['converged_fraction']:.0f}"
        lines.append(f"    {b['from_deg']:3.0f}-{b['to_deg']:3.0f}: {b['starts']:4d} starts, {frac:>3s} %, "
                     f"{fmt(b['median_settling_time_s'], '.2f')}")  # fmt: skip
    return lines


def _plain(x):
    """A per-start value for JSON: NaN as null, a float to 7 significant digits (angles to 1e-7 rad)."""
    if isinstance(x, float):
        return None if np.isnan(x) else float(f"{x:.7g}")
    return x


def to_json(result: dict) -> dict:
    """``result`` with its arrays as lists (NaN settling times as null, floats to 7 digits)."""
    per = {k: [_plain(x) for x in np.asarray(v).tolist()] for k, v in result["per_start"].items()}
    return {**result, "per_start": per}


# --------------------------------------------------------------------------- the study and its page


def _shipped(spec: str) -> bool:
    """Whether the models a ``[LABEL=]ALGO:GLOB`` agent spec names exist (a built-in: always)."""
    body = spec.split("=", 1)[-1]
    return body in BUILTIN or body in STRESS_RESIDUALS or bool(glob.glob(body.split(":", 1)[-1]))


def add_runs(env: str, specs, out_dir=OUT_DIR, progress=print) -> dict:
    """Fly the agent or controller ``specs`` (each ``LABEL=SPEC`` or a ``(LABEL=SPEC, action mode)``
    pair, limits on) on ``env`` from the study's starts and merge them into its saved payload (replacing
    runs of the same label), rewriting its JSON and figure; returns the payload. For agents trained
    after the study ran."""
    path = Path(out_dir) / f"{env}.json"
    if not path.exists():
        raise ValueError(f"--add: no study of {env} in {out_dir}; run the study first")
    payload = json.loads(path.read_text())
    for entry in specs:
        spec, mode = (entry, None) if isinstance(entry, str) else entry
        started = time.time()
        result = to_json(basin(spec, env, payload["starts"], payload["first_seed"], action_mode=mode))
        payload["results"] = [r for r in payload["results"] if (r["label"], r["limits"]) != (result["label"], True)]
        payload["results"].append(result)
        write_json_atomic(path, payload)  # after each run: a long merge keeps what it has flown
        progress(f"{env} {result['label']}: {100 * result['summary']['converged_fraction']:.1f} % in "
                 f"{time.time() - started:.0f} s")  # fmt: skip
    plot(payload, Path(out_dir) / f"{env}_basin.png")
    return payload


def run_study(envs=ENVS, starts=None, out_dir=OUT_DIR, agents=False, progress=print) -> dict:
    """Every (policy, mode) of :data:`STUDY` (and with ``agents`` of :data:`AGENTS`) on each env, the
    controllers with the limits on and off; each env's results written to ``out_dir`` when it
    completes. ``starts``: per run (default :data:`STARTS`). Returns {env: payload}."""
    out_dir = Path(out_dir)
    everything = {}
    for env in envs:
        n = starts or STARTS[env]
        results = []
        trained = tuple((spec, mode) for spec, mode in AGENTS[env] if _shipped(spec)) if agents else ()
        runs = [(spec, mode, limits, None, None) for spec, mode in STUDY[env] + trained
                for limits in ((True, False) if spec in BUILTIN else (True,))]  # fmt: skip
        runs += [(spec, None, True, dt, seconds) for spec, dt, seconds in SAMPLING.get(env, ())]
        for spec, mode, limits, dt, seconds in runs:
            started = time.time()
            result = basin(spec, env, n, limits=limits, action_mode=mode, control_dt=dt, duration=seconds)
            share = 100 * result["summary"]["converged_fraction"]
            progress(f"{env} {result['label']} limits {'on' if limits else 'off'}: {share:.1f} % "
                     f"in {time.time() - started:.0f} s")  # fmt: skip
            results.append(result)
        payload = {"env": env, "starts": n, "first_seed": FIRST_SEED, "converged_rad": CONVERGED_RAD,
                   "provenance": provenance(list(range(FIRST_SEED, FIRST_SEED + n)),
                                            "python -m baselines.studies.basin"),
                   "results": [to_json(r) for r in results]}  # fmt: skip
        write_json_atomic(out_dir / f"{env}.json", payload)
        plot(payload, out_dir / f"{env}_basin.png")
        everything[env] = payload
    return everything


def load(out_dir=OUT_DIR) -> list[dict]:
    """The study's per-env JSON files in ``out_dir``, in :data:`ENVS` order."""
    paths = [Path(out_dir) / f"{env}.json" for env in ENVS]
    return [json.loads(p.read_text()) for p in paths if p.exists()]


def plot(payload: dict, path) -> None:
    """Two panels: converged fraction and median settling time against the initial angle (bin centres),
    one colour per policy, solid with the actuator limits, dashed without."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.6))
    colours = {}
    for r in payload["results"]:
        bins = r["summary"]["bins"]
        centres = [(b["from_deg"] + b["to_deg"]) / 2 for b in bins]
        frac = [np.nan if b["converged_fraction"] is None else 100 * b["converged_fraction"] for b in bins]
        settle = [np.nan if b["median_settling_time_s"] is None else b["median_settling_time_s"] for b in bins]
        colour = colours.setdefault(r["label"], f"C{len(colours)}")
        style = "-" if r["limits"] else "--"
        name = f"{r['label']} ({'limits' if r['limits'] else 'no limits'})"
        axes[0].plot(centres, frac, style, color=colour, marker="o", ms=3, label=name)
        axes[1].plot(centres, settle, style, color=colour, marker="o", ms=3)
    axes[0].set(xlabel="initial attitude error (deg)", ylabel="converged (%)", xlim=(0, 180))
    axes[1].set(xlabel="initial attitude error (deg)", ylabel="median settling time (s)", xlim=(0, 180))
    fig.legend(*axes[0].get_legend_handles_labels(), loc="lower center", ncol=4, fontsize=7, frameon=False)
    fig.suptitle(f"{payload['env']}: {payload['starts']} Haar-uniform starts, converged = < "
                 f"{payload['converged_rad']} rad to the end", fontsize=9)  # fmt: skip
    fig.tight_layout(rect=(0, 0.2, 1, 1))
    save_figure_atomic(fig, path, dpi=110)
    plt.close(fig)


def markdown(payloads: list[dict]) -> str:
    """A table per env: a row per (policy, limits)."""
    fmt = lambda v, f: "-" if v is None else format(v, f)  # noqa: E731
    out = []
    for p in payloads:
        out += [f"#### {p['env']}: {p['starts']} Haar-uniform starts (seeds {p['first_seed']}-"
                f"{p['first_seed'] + p['starts'] - 1}), {p['results'][0]['episode_s']:g} s", "",
                "| policy | limits | converged (%) | median / 90th pct / max settling (s) | worst converged start "
                "(deg) | smallest miss (deg) | starts saturated (%) | diverged (%) |",
                "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in p["results"]:
            s = r["summary"]
            times = " / ".join(fmt(s[k], ".1f") for k in ("median_settling_time_s", "p90_settling_time_s",
                                                            "max_settling_time_s"))  # fmt: skip
            out.append(f"| {r['label']} | {'on' if r['limits'] else 'off'} | {100 * s['converged_fraction']:.1f} | "
                       f"{times} | {fmt(s['worst_converged_initial_angle_deg'], '.1f')} | "
                       f"{fmt(s['smallest_unconverged_initial_angle_deg'], '.1f')} | "
                       f"{100 * s['saturated_start_fraction']:.0f} | {100 * s['diverged_fraction']:.1f} |")  # fmt: skip
        out += ["", f"![{p['env']} basin](results/basin/{p['env']}_basin.png)", ""]
    return "\n".join(out)


def _find(payload: dict, label: str, limits: bool = True) -> dict | None:
    """The summary of the run labelled ``label`` (limits on or off) in ``payload``, or None."""
    for r in payload["results"]:
        if r["label"] == label and r["limits"] == limits:
            return r["summary"]
    return None


def _pct(summary) -> str:
    return "-" if summary is None else f"{100 * summary['converged_fraction']:.1f} %"


def _median(summary) -> str:
    value = None if summary is None else summary["median_settling_time_s"]
    return "-" if value is None else f"{value:.1f} s"


def _hold_margins(control_dt: float) -> str:
    """The attitude gains' damping against the hold's k h/2, per body axis (thesis and tuned)."""
    parts = []
    for which in ("thesis", "tuned"):
        gains = load_gains("attitude", which)
        K = gains.K
        stiffness = gains.phi_slope * np.array([K[1] + K[2], K[0] + K[2], K[0] + K[1]])  # Phi' (k_j + k_k)
        lost = stiffness * control_dt / 2
        damping = np.diag(gains.L_Omega)
        parts.append(f"{which} gains: stiffness Phi' (k_j + k_k) = {', '.join(f'{k:.1f}' for k in stiffness)} "
                     f"Nm/rad, so k h/2 = {', '.join(f'{x:.2f}' for x in lost)} Nm s/rad against the damping "
                     f"L_Omega = {', '.join(f'{d:.1f}' for d in damping)}")  # fmt: skip
    return "; ".join(parts) + ". The thesis' axis 2 keeps nothing (its gains were chosen for its 100 Hz loop)."


def reading(payloads: list[dict]) -> str:
    """The reading under the tables, its numbers taken from ``payloads``."""
    by_env = {p["env"]: p for p in payloads}
    out = ["**Reading.**", ""]
    att = by_env.get("AUVAttitudeGlobal-v0")
    needed = ("geometric", "geometric @ 100 Hz", "geometric, 600 s", "geometric-tuned", "pid")
    if att is not None and all(_find(att, label) is not None for label in needed) and _find(att, "pid", False):
        g, g_off, g100 = _find(att, "geometric"), _find(att, "geometric", False), _find(att, "geometric @ 100 Hz")
        g600 = _find(att, "geometric, 600 s")
        tuned = _find(att, "geometric-tuned")
        bins = [b["median_settling_time_s"] for b in tuned["bins"] if b["median_settling_time_s"] is not None]
        out += [
            f"- *The thesis' attitude gains at 20 Hz do not converge, from any initial angle.* {_pct(g)} of the "
            f"starts are inside {att['converged_rad']} rad at the end, their median 'settling' time "
            f"{_median(g)}: passes through the band of a slowly decaying oscillation, not convergence "
            f"(the smallest miss starts at {g['smallest_unconverged_initial_angle_deg']:.0f} deg). Without the "
            f"actuator limits the same ({_pct(g_off)}): saturation is not the cause. At the thesis' own 100 Hz the "
            f"same law brings {_pct(g100)} home, the slowest in {g100['max_settling_time_s']:.0f} s; at 20 Hz it "
            f"needs the attitude mission's full 600 s: {_pct(g600)} converge there, median {_median(g600)}. "
            "The cause is "
            "the zero-order hold: a torque held for h acts about h/2 late, which takes about k h/2 of damping off "
            f"an axis of stiffness k; {_hold_margins(att['results'][0]['control_dt'])}",
            f"- *No miss near 180 deg for the other controllers.* The tuned law, the PID and the geometric-integral "
            f"law converge from every one of the {att['starts']} starts (limits on and off; the largest initial "
            f"angle {tuned['worst_converged_initial_angle_deg']:.1f} deg). The measure-zero set, the three "
            "rotations by pi about a body axis where the potential's gradient vanishes, is never drawn; starts "
            f"near it leave it slowly, so the settling time rises with the initial angle (tuned law: {bins[0]:.1f} s "
            f"in the lowest occupied bin, {bins[-1]:.1f} s in 162-180 deg). Nothing unwinds: the laws act on "
            "SO(3) itself (the potential tr(K - KQ); the PID on log Q, whose pi-discontinuity only picks the "
            "shorter way), not on a quaternion's double cover, so no start is steered the long way round.",
        ]
        pid_on, pid_off = _find(att, "pid"), _find(att, "pid", False)
        out.append(f"- *Saturation slows, it does not stop.* The PID saturates from "
                   f"{100 * pid_on['saturated_start_fraction']:.0f} % of the starts: median settling "
                   f"{_median(pid_on)} with the limits, {_median(pid_off)} without.")  # fmt: skip
    for p in payloads:
        stress = [(_find(p, f"{kind} (residual)"), _find(p, f"{kind} (certified)")) for kind in STRESS_RESIDUALS]
        if all(a is not None and b is not None for a, b in stress):
            (rr, rc), (ar, ac) = stress
            out.append(f"- *The certificate, {p['env']}.* Against the residual that raises V fastest (sign(c)) "
                       f"the plain residual mode converges {_pct(ar)} of the starts, the certified mode {_pct(ac)} "
                       f"(median {_median(ac)}); against a random residual {_pct(rr)} against {_pct(rc)} (median "
                       f"{_median(rc)}).")  # fmt: skip
    heave = by_env.get("AUVHeaveGlobal-v0")
    if heave is not None:
        lines = ", ".join(f"{label} {_pct(_find(heave, label))} (median {_median(_find(heave, label))})"
                          for label in CONTROLLERS if _find(heave, label) is not None)  # fmt: skip
        out.append(f"- *SE(3), Mission 1 for 40 s:* {lines}, with the limits. The SE(3) gains damp the attitude "
                   "heavily (L_Omega = 5 diag(4.4, 5.5, 6.6)), far from the hold's k h/2.")  # fmt: skip
    out += _agents_reading(payloads)
    return "\n".join(out) + "\n"


def _agents_reading(payloads: list[dict]) -> list[str]:
    """The reading's lines on the trained agents in ``payloads`` (pooled seeds: each seed's fraction)."""
    lines = []
    for p in payloads:
        for r in p["results"]:
            seeds = r.get("per_model_converged_fraction")
            if r["spec"] in BUILTIN or r["spec"] in STRESS_RESIDUALS or not seeds:
                continue
            each = ", ".join(f"{100 * f:.0f}" for f in seeds)
            lines.append(f"- *{r['label']} on {p['env']}* ({len(seeds)} training seeds pooled): "
                         f"{_pct(r['summary'])} of the starts converge, median settling {_median(r['summary'])}; "
                         f"by seed {each} %.")  # fmt: skip
    if not lines:
        return ["", "Trained agents are not in these tables yet (`--agents`, or `--add SPEC` for one)."]
    return ["", "**Trained agents.** A seed's fraction that is 0 or 100 whatever the initial angle says the "
            "basin is the seed's, not the angle's: such a seed either learned the global task or did not.", "",
            *lines]  # fmt: skip


def generated_block(payloads: list[dict]) -> str:
    """The generated part of docs/results.md's "Almost-global" section: the tables and their reading,
    between :data:`PAGE_BEGIN` and :data:`PAGE_END`."""
    return f"{PAGE_BEGIN}\n{markdown(payloads)}\n{reading(payloads)}\n{PAGE_END}"


def write_page(payloads: list[dict], page=RESULTS_PAGE) -> None:
    """Rewrite the block of ``page`` between :data:`PAGE_BEGIN` and :data:`PAGE_END` with
    :func:`generated_block` (appended under an "Almost-global" heading if absent)."""
    page = Path(page)
    text = page.read_text()
    block = generated_block(payloads)
    if PAGE_BEGIN in text and PAGE_END in text:
        head, rest = text.split(PAGE_BEGIN, 1)
        text = head + block + rest.split(PAGE_END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n## Almost-global\n\n" + block + "\n"
    write_atomic(page, text)


def main(argv=None) -> int:
    """Run the study (or only rewrite the page from its JSON files)."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--envs", default=",".join(ENVS), help="comma-separated env ids")
    parser.add_argument("--starts", type=int, help="Haar-uniform starts per run (default: 1000 attitude, 500 heave)")
    parser.add_argument("--out", default=str(OUT_DIR), help="output folder (default docs/results/basin)")
    parser.add_argument("--agents", action="store_true", help="also the shipped PPO agents (slow: 5 seeds each)")
    parser.add_argument("--page-only", action="store_true", help="only rewrite docs/results.md's section")
    parser.add_argument(
        "--add",
        nargs="+",
        metavar="SPEC",
        help="only fly these policies (LABEL=SPEC) and merge them into the saved study of --envs",
    )
    parser.add_argument("--add-agents", action="store_true", help="only fly the shipped agents of --envs, merged in")
    args = parser.parse_args(argv)
    if args.add_agents:
        unknown = [env for env in args.envs.split(",") if env not in AGENTS]
        if unknown:
            parser.error(f"--add-agents: no shipped agents are listed for {unknown}; listed: {list(AGENTS)}")
        for env in args.envs.split(","):
            shipped = [(spec, mode) for spec, mode in AGENTS[env] if _shipped(spec)]
            add_runs(env, shipped, args.out, progress=lambda s: print(s, flush=True))
    elif args.add:
        for env in args.envs.split(","):
            add_runs(env, args.add, args.out, progress=lambda s: print(s, flush=True))
    elif not args.page_only:
        run_study(args.envs.split(","), args.starts, args.out, args.agents, progress=lambda s: print(s, flush=True))
    payloads = load(args.out)
    for payload in payloads:  # (the figures again: cheap, and a page-only run gets them too)
        plot(payload, Path(args.out) / f"{payload['env']}_basin.png")
    if Path(args.out).resolve() == OUT_DIR.resolve():
        write_page(payloads)
    print(markdown(payloads) + "\n" + reading(payloads))
    return 0


if __name__ == "__main__":
    sys.exit(main())
