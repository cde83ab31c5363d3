"""The second stage of a ``tune-rl`` search: its best few trials trained again at the benchmark's run
length and chosen on that score (multi-fidelity; docs/tuning.md, "Re-scored at the full length").

A search scores each configuration on runs shorter than the benchmark's (PPO: 300,000 of 1M steps),
which favours configurations that learn fast early and may stall later (docs/edition2.md, equal
tuning). Re-scoring the top ``top`` trials, each on the search's training seeds at ``timesteps`` and on
the same validation seeds, picks the entry by what the benchmark measures, for a fixed and stated
extra cost (``top`` x seeds runs). The record, ``STEM_ENV_rescore.json`` beside the search's, keeps every
run as it finishes, so an interrupted rescore resumes where it stopped.
"""

from __future__ import annotations

import json
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from auv_gym.validation import positive_int

from ..io import write_json_atomic
from .tune_rl import SEED_STRIDE, _seeded_runs, to_entry


def rescore_record(trials_json: Path) -> Path:
    """Where the rescore of the search recorded in ``STEM_ENV_trials.json`` is written."""
    return trials_json.with_name(trials_json.name.replace("_trials.json", "_rescore.json"))


def candidates(record: dict, top: int) -> list[dict]:
    """The ``top`` best finished trials of a search record, best first (rank 1 is the search's choice): as
    the search chose, among the trials scored to the end if any are (an ASHA search stops some early)."""
    finished = [t for t in record["trials"] if t["error"] is None and t["val_return"] is not None]
    complete = [t for t in finished if t["reports"] == record["budget"]["reports_per_trial"]] or finished
    ranked = sorted(complete, key=lambda t: -t["val_return"])[:top]
    return [{"rank": i + 1, "config": t["config"], "search_score": t["val_return"]} for i, t in enumerate(ranked)]


def score_run(algo: str, env_id: str, entry: dict, timesteps: int, seed: int, env_options: dict,
              val_seeds: list) -> dict:  # fmt: skip
    """Train one run of ``entry`` (training seed ``seed``) and score it at its end on ``val_seeds``, as a
    search's trial scores each of its runs; one thread (a process of its own per run)."""
    import yaml

    from .ray_runtime import limit_threads

    limit_threads(1)
    start, last = time.time(), {}
    with tempfile.TemporaryDirectory(prefix="auv-gym-rescore-") as tmp:
        hp_file = Path(tmp) / "hyperparams.yml"
        hp_file.write_text(yaml.safe_dump({env_id: entry}, sort_keys=False))
        _seeded_runs(algo, env_id, timesteps, int(entry.get("n_envs", 8)), env_options, hp_file, seed,
                     val_seeds, 1, Path(tmp), last.update)  # fmt: skip
    return {"val_return": last["val_return"], "val_rms_position_error": last["val_rms_position_error"],
            "timesteps": last["timesteps"], "seconds": time.time() - start}  # fmt: skip


def rescore(trials_json, base: dict, *, top: int = 3, timesteps: int, workers: int = 1, echo=print,
            run=score_run) -> dict:  # fmt: skip
    """Re-score the ``top`` best trials of the search in ``trials_json`` at ``timesteps`` env steps per run.

    Args:
        trials_json (str | os.PathLike): a ``tune-rl`` search's ``STEM_ENV_trials.json``.
        base (dict): the entry the search started from (its trials' entries are ``to_entry(base, config)``;
            checked against the record's best).
        top: trials re-scored, the search's best first.
        timesteps: env steps of each run (the benchmark's run length).
        workers: runs at once, each in a process of its own (1: in this process, one after the other).
        run (Callable): the function that trains and scores one run (:func:`score_run`; a test passes a
            stand-in).

    Returns:
        The record written to :func:`rescore_record`: each candidate's runs and score (the mean of its runs'
        validation returns), ``best`` (the entry of the highest score), ``chosen_rank`` and the ``budget``.
    """
    trials_json = Path(trials_json)
    record = json.loads(trials_json.read_text())
    top, timesteps = positive_int(top, "top"), positive_int(timesteps, "timesteps")
    workers = positive_int(workers, "workers")
    algo, env_id = record["algo"], record["env"]
    if to_entry(algo, base, candidates(record, 1)[0]["config"]) != record["best"]:
        raise ValueError(f"base: not the entry the search in {trials_json} started from (its best differs)")
    seeds = [record["train_seed"] + SEED_STRIDE * j for j in range(record["budget"]["seeds_per_trial"])]
    settings = {"source": trials_json.name, "algo": algo, "env": env_id, "env_options": record["env_options"],
                "top": top, "timesteps": timesteps, "train_seeds": seeds,
                "validation_seeds": record["validation_seeds"]}  # fmt: skip
    out = rescore_record(trials_json)
    state = json.loads(out.read_text()) if out.exists() else None
    if state is not None and state["settings"] != settings:
        changed = sorted(k for k in settings if state["settings"].get(k) != settings[k])
        raise ValueError(f"{out} was written with other settings ({', '.join(changed)}): remove it to start again")
    if state is not None and "best" in state:
        return state
    state = state or {"settings": settings, "wall_time_s": 0.0, "candidates": candidates(record, top), "runs": []}
    done = {(r["rank"], r["seed"]) for r in state["runs"]}
    jobs = [(c, seed) for c in state["candidates"] for seed in seeds if (c["rank"], seed) not in done]
    echo(f"rescore {algo} on {env_id}: {len(state['candidates'])} trials x {len(seeds)} seeds of {timesteps:,} "
         f"steps, {len(jobs)} runs to go")  # fmt: skip
    start, spent = time.time(), state["wall_time_s"]

    def keep(candidate: dict, seed: int, result: dict) -> None:
        state["runs"].append({"rank": candidate["rank"], "seed": seed, **result})
        state["wall_time_s"] = spent + time.time() - start
        write_json_atomic(out, state)
        echo(f"  trial ranked {candidate['rank']} (search {candidate['search_score']:.1f}), seed {seed}: "
             f"{result['val_return']:.1f} in {result['seconds']:.0f} s ({len(state['runs'])} of "
             f"{len(state['candidates']) * len(seeds)})")  # fmt: skip

    def args(c: dict, seed: int) -> tuple:
        entry = to_entry(algo, base, c["config"])
        return algo, env_id, entry, timesteps, seed, record["env_options"], record["validation_seeds"]

    if workers == 1:
        for c, seed in jobs:
            keep(c, seed, run(*args(c, seed)))
    else:
        with ProcessPoolExecutor(workers, mp_context=get_context("spawn")) as pool:
            futures = {pool.submit(run, *args(c, seed)): (c, seed) for c, seed in jobs}
            for future in as_completed(futures):
                keep(*futures[future], future.result())
    return _finish(state, algo, base, out)


def _finish(state: dict, algo: str, base: dict, out: Path) -> dict:
    """Score each candidate (the mean of its runs), choose the best, add the budget; write the record."""
    for c in state["candidates"]:
        runs = sorted((r for r in state["runs"] if r["rank"] == c["rank"]), key=lambda r: r["seed"])
        c["seed_returns"] = [r["val_return"] for r in runs]
        c["score"] = float(np.mean(c["seed_returns"]))
    chosen = max(state["candidates"], key=lambda c: c["score"])
    state["chosen_rank"], state["best_score"] = chosen["rank"], chosen["score"]
    state["best"] = to_entry(algo, base, chosen["config"])
    steps = int(sum(r["timesteps"] for r in state["runs"]))
    state["budget"] = {"training_runs": len(state["runs"]), "env_steps": steps,
                       "run_seconds": float(sum(r["seconds"] for r in state["runs"])),
                       "wall_time_s": state["wall_time_s"]}  # fmt: skip
    write_json_atomic(out, state)
    return state
