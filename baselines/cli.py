"""The ``auv-gym`` command line: train, evaluate, compare, tune, hyperparams, reproduce, quickstart, basin,
sweep, tune-rl.

A short dispatcher: each subcommand parses its arguments and calls the harness (:mod:`baselines.harness`)
or a study (:mod:`baselines.studies`), which check what the arguments mean. Every subcommand has
``--help``. Errors print one line (``auv-gym: error: ...``) and exit with 2.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path

from baselines.harness.worlds import disturbance_options

ALGO_CHOICES = ("ppo", "sac", "td3", "sbx-sac", "sbx-td3")  # baselines.policies.rl.ALGOS
MODE_CHOICES = ("direct", "residual", "certified", "thrusters", "residual-thrusters")  # sweep_spec.MODES (a test)

USAGE = """\
Train reinforcement-learning agents on the ODIN underwater vehicle's Gymnasium environments and compare
them, on fixed evaluation seeds, with the thesis' geometric controller and the other baselines.

Start here:
  auv-gym quickstart                                   train PPO briefly, then compare it with the baselines
  auv-gym evaluate --env AUVHeave-v0 --policy geometric-tuned
  auv-gym train --env AUVHeave-v0 --out runs/heave_ppo
  auv-gym compare --env AUVHeave-v0 --policies pid,geometric-tuned,ppo:runs/heave_ppo

Environments: {envs}.
Policies: {builtin};
  or a trained agent, ALGO:RUN_FOLDER with ALGO one of {algos} (auv-gym train's runs, rl-zoo3's,
  the shipped agents/...).
Worlds: nominal (default), ocean, ocean-train (--disturbances).
Each command has --help. Errors print one line (auv-gym: error: ...) and exit with 2.
"""


class OneLineErrorParser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors are one line, ``auv-gym: error: ...``, and exit 2 (the
    same form as every other error of the command; ``--help`` shows the usage)."""

    def error(self, message):
        self.exit(2, f"auv-gym: error: {message} (see {self.prog} --help)\n")

    def format_help(self):
        """The help, its descriptions (docstrings among them) without reStructuredText markup."""
        return plain_text(super().format_help())


_RST_MARKUP = re.compile(r":[a-z]+:`(~?)([^`]+)`|``([^`]+)``|`([^`]+)`")


def plain_text(text: str) -> str:
    """``text`` without reStructuredText inline markup, which argparse would show raw: double-backquoted
    literals and roles (``:mod:``, ``:func:``, ``:class:``...) keep their text; a ``~`` target its last name."""

    def strip(m):
        tilde, target, literal, single = m.groups()
        if target is not None:
            return target.rsplit(".", 1)[-1] if tilde else target
        return literal if literal is not None else single

    return _RST_MARKUP.sub(strip, text)


def _int_at_least(minimum: int):
    """An argparse type: an integer >= ``minimum`` (``inf``, ``1.5`` and words are refused)."""

    bound = "> 0" if minimum == 1 else f">= {minimum}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer {bound}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be {bound}, got {text}")
        return value

    return parse


_positive_int = _int_at_least(1)
_nonnegative_int = _int_at_least(0)


def _severity(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text!r}") from None
    if not (value >= 0 and value != float("inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text}")
    return value


_SEVERITY_HELP = "multiply every disturbance range by this: 0 nominal, 1 the preset (default), 2 doubled"


# --------------------------------------------------------------------------- subcommands


def cmd_train(args) -> None:
    from baselines.harness.training import train

    options = {"action_mode": args.action_mode} if args.action_mode != "direct" else {}
    options.update(disturbance_options(args.disturbances, args.severity))
    mode = "" if args.action_mode == "direct" else f"_{args.action_mode}"
    out = args.out or f"runs/{args.env}_{args.algo}{mode}_s{args.seed}"
    config = train(args.algo, args.env, args.timesteps, args.seed, args.n_envs, out, options, args.hyperparams,
                   args.tensorboard, progress_bar=not args.no_progress)  # fmt: skip
    asked = f" ({config['requested_timesteps']} asked; SB3 runs whole rollouts)"
    asked = asked if config["requested_timesteps"] != config["timesteps"] else ""
    print(f"trained {config['algo']} on {config['env']} for {config['timesteps']} steps{asked} in "
          f"{config['wall_time_s']:.0f} s ({config['steps_per_s']:.0f} steps/s): {out}")  # fmt: skip


def cmd_evaluate(args) -> None:
    from baselines.harness.evaluation import evaluation_seeds, summary_lines
    from baselines.harness.specs import evaluate_spec, evaluation_record
    from baselines.io import write_json_atomic

    split, seeds = evaluation_seeds(args.env, args.split, args.seed, args.episodes)
    world = disturbance_options(args.disturbances, args.severity)
    result = evaluate_spec(args.policy, args.env, seeds, extra_options=world, split=split)
    s = result["summary"]
    where = f"{args.env} ({split} split)" if split else args.env
    print(f"{result['label']} on {where}, {s['episodes']} episodes (mean ± std, worst 10% mean):")
    print("\n".join(summary_lines(s)))
    if args.json:
        write_json_atomic(args.json, evaluation_record(result, args.env, args.policy, seeds, split))


def cmd_compare(args) -> None:
    from baselines.harness.compare import compare
    from baselines.harness.evaluation import evaluation_seeds

    specs = [s.strip() for s in args.policies.split(",") if s.strip()]
    split, seeds = evaluation_seeds(args.env, args.split, args.seed, args.episodes)
    world = disturbance_options(args.disturbances, args.severity)
    result = compare(args.env, specs, seeds, args.out, world, split=split)
    print(result["table"])
    print(f"table, JSON and figures in {args.out}")


def cmd_tune(args) -> None:
    from baselines.harness.tuning import tune_all

    controllers = (args.controllers or ("geometric" if args.method == "gradient" else "geometric,pid")).split(",")
    if "nmpc" in controllers:  # the NMPC's settings: Optuna only, on their own table (docs/nmpc.md)
        from baselines.harness.tuning import NMPC_TUNE_OUT, TUNE_OUT, tune_nmpc_all

        if controllers != ["nmpc"] or args.method != "optuna":
            raise ValueError("--controllers nmpc is tuned alone, with --method optuna")
        if args.disturbances is not None:
            raise ValueError("--controllers nmpc is tuned in the nominal world only: leave out --disturbances")
        out = NMPC_TUNE_OUT if args.out == TUNE_OUT else args.out
        tune_nmpc_all(args.missions.split(","), args.trials, args.seeds_per_trial, out, resume=args.resume)
        print(f"tuned NMPC settings in {out}")
        return
    tune_all(args.missions.split(","), controllers, args.iterations, args.population, args.out, method=args.method,
             trials=args.trials, seeds_per_trial=args.seeds_per_trial, vehicle=args.vehicle,
             resume=args.resume, disturbances=args.disturbances)  # fmt: skip
    print(f"tuned gains in {args.out}")


def cmd_hyperparams(args) -> None:
    from baselines.harness.training import shipped_hyperparams

    text = shipped_hyperparams(args.algo)
    if args.out:
        from baselines.io import write_atomic

        write_atomic(args.out, text)
        print(f"wrote {args.out} (rl-zoo3 format: python -m rl_zoo3.train --conf-file {args.out} ...)")
    else:
        sys.stdout.write(text)


def cmd_reproduce(args) -> None:
    from baselines.studies.reproduction import reproduce

    reproduce(args.out, n_samples=args.samples, seed=args.seed)


def cmd_quickstart(args) -> None:
    """Train PPO briefly on AUVHeave-v0, then compare it with the geometric and open-loop baselines."""
    from baselines.harness.compare import compare
    from baselines.harness.evaluation import evaluation_seeds
    from baselines.harness.training import train

    _, seeds = evaluation_seeds("AUVHeave-v0", episodes=args.episodes)
    start = time.time()
    run = Path(args.out) / "ppo"
    print(f"[1/2] training PPO on AUVHeave-v0 for {args.timesteps} steps")
    config = train("ppo", "AUVHeave-v0", args.timesteps, args.seed, None, run, progress_bar=not args.no_progress)
    print(f"      trained in {config['wall_time_s']:.0f} s ({config['steps_per_s']:.0f} steps/s)")
    print(f"[2/2] comparing on {len(seeds)} fixed evaluation seeds")
    specs = ["open-loop", "geometric", "geometric-tuned", f"ppo:{run}"]
    result = compare("AUVHeave-v0", specs, seeds, args.out)
    print(result["table"])
    print(f"done in {time.time() - start:.0f} s; table, JSON and figures in {args.out}")


def cmd_basin(args) -> None:
    """Fly one policy from N Haar-uniform initial attitudes (baselines/studies/basin.py)."""
    from baselines.io import write_json_atomic
    from baselines.studies.basin import basin, summary_lines, to_json

    result = basin(
        args.policy, args.env, args.starts, args.seed, limits=not args.no_limits, action_mode=args.action_mode
    )
    print("\n".join(summary_lines(result)))
    if args.json:
        write_json_atomic(args.json, to_json(result))


def cmd_sweep(args) -> None:
    """Run or resume a sweep (exit 1 if a job failed, 130 if interrupted)."""
    from baselines.harness.sweep import run_sweep

    report = run_sweep(args.spec, args.out, address=args.address, max_concurrent=args.max_concurrent,
                       dry_run=args.dry_run, num_cpus=args.num_cpus, progress=not args.no_progress)  # fmt: skip
    if report["interrupted"]:
        raise SystemExit(130)
    if report["failed"]:
        raise SystemExit(1)


def cmd_tune_rl(args) -> None:
    """Search RL hyperparameters on Ray Tune (exit 1 if every trial failed, 130 if interrupted: resumable)."""
    from baselines.harness.tune_rl import tune_rl

    try:
        tune_rl(args.algo, args.env, args.trials, address=args.address, timesteps=args.timesteps, out=args.out,
                action_mode=args.action_mode, disturbances=args.disturbances, duration=args.duration,
                hyperparams=args.hyperparams,
                train_seed=args.train_seed, reports=args.reports, max_concurrent=args.max_concurrent, cpus=args.cpus,
                num_cpus=args.num_cpus, seed=args.seed, seeds_per_trial=args.seeds_per_trial)  # fmt: skip
    except RuntimeError as exc:
        print(f"auv-gym: error: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    except KeyboardInterrupt as exc:
        print(f"interrupted{f': {exc}' if str(exc) else ''}; run the same command again to resume", flush=True)
        raise SystemExit(130) from None


# --------------------------------------------------------------------------- parser


def _add_eval_arguments(p) -> None:
    p.add_argument("--env", required=True, help="env id, e.g. AUVHeave-v0")
    p.add_argument("--episodes", type=_positive_int, default=20, help="evaluation episodes (default 20)")
    p.add_argument("--seed", type=_nonnegative_int, default=None,
                   help="first evaluation seed: seeds SEED..SEED+EPISODES-1 (default 1000); on the test split "
                   "the test episodes SEED..SEED+EPISODES-1 of 0-99 (default 0)")  # fmt: skip
    p.add_argument("--split", choices=["train", "test"], default="train",
                   help="AUVTrack-v0: train-split references drawn from the seeds (default) or the fixed "
                   "test set (docs/track.md); the thesis envs have no test split")  # fmt: skip
    p.add_argument("--disturbances", default=None,
                   help="evaluation world: nominal (default; or none), ocean or ocean-train "
                   "(auv_gym.disturbances)")  # fmt: skip
    p.add_argument("--severity", type=_severity, default=1.0, help=_SEVERITY_HELP)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``auv-gym`` and its subcommands."""
    from auv_gym.envs.registry import ENVS
    from baselines.harness.specs import BUILTIN
    from baselines.harness.tuning import TUNE_OUT

    usage = USAGE.format(envs=", ".join(ENVS), builtin=", ".join(BUILTIN), algos=", ".join(ALGO_CHOICES))
    parser = OneLineErrorParser(prog="auv-gym", description=usage,
                                formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineErrorParser)

    p = sub.add_parser("train", help="train an SB3 agent (VecNormalize, periodic evaluation, checkpoints)")
    p.add_argument("--algo", choices=ALGO_CHOICES, default="ppo", help="the SB3 algorithm (default ppo)")
    p.add_argument("--env", required=True, help="env id, e.g. AUVHeave-v0")
    p.add_argument("--timesteps", type=_positive_int, help="default: the YAML's n_timesteps")
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="training seed (default 0)")
    p.add_argument("--n-envs", type=_positive_int, help="default: the YAML's n_envs")
    p.add_argument("--out", help="run folder (default runs/ENV_ALGO_sSEED)")
    p.add_argument("--action-mode", choices=MODE_CHOICES, default="direct",
                   help="direct (default): the action is the wrench; residual: it is added to the tuned "
                   "geometric controller's output; certified: that residual, corrected to keep the law's "
                   "Lyapunov decrease (auv_gym.certified); thrusters: one command per thruster; "
                   "residual-thrusters: the residual through the allocator (docs/thrusters.md)")  # fmt: skip
    p.add_argument("--disturbances", default=None,
                   help="training world: nominal (default; or none), ocean-train or ocean")  # fmt: skip
    p.add_argument("--severity", type=_severity, default=1.0, help=_SEVERITY_HELP)
    p.add_argument("--hyperparams", help="rl-zoo3-format YAML (default: the shipped one, see auv-gym hyperparams)")
    p.add_argument("--tensorboard", action="store_true", help="log to OUT/tensorboard")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="evaluate one policy on fixed seeds")
    _add_eval_arguments(p)
    p.add_argument("--policy", required=True,
                   help=f"{', '.join(BUILTIN)}, ALGO:RUN_FOLDER or RUN_FOLDER (LABEL=SPEC names it)")  # fmt: skip
    p.add_argument("--json", help="write the per-episode metrics and summary here")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("compare", help="compare policies: table, JSON and plots")
    _add_eval_arguments(p)
    p.add_argument("--policies", required=True,
                   help="comma-separated specs, e.g. geometric,pid,ppo:runs/x (LABEL=SPEC names one)")  # fmt: skip
    p.add_argument("--out", default="runs/compare", help="output folder (default runs/compare)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("tune", help="tune the controllers' gains (CEM, Optuna CMA-ES or the JAX gradient)",
                       description="Tune the geometric and PID gains on the missions (training seeds only) by "
                       "the cross-entropy method of baselines/harness/tuning.py (about 7 minutes on 2 cores "
                       "with the defaults), Optuna's CMA-ES (--method optuna, TRIALS x SEEDS_PER_TRIAL episodes "
                       "per mission; docs/tuning.md) or the JAX gradient.")  # fmt: skip
    p.add_argument("--missions", default="heave,surge,survey,attitude",
                   help="comma-separated (default heave,surge,survey,attitude)")  # fmt: skip
    p.add_argument("--controllers", default=None,
                   help="comma-separated, of geometric, pid, geometric-integral (default geometric,pid; "
                   "geometric with --method gradient); or nmpc alone, with --method optuna: the NMPC's "
                   "settings, written to runs/nmpc_tuned.json unless --out names a file")  # fmt: skip
    p.add_argument("--method", choices=("cem", "gradient", "optuna"), default="cem",
                   help="cem (default): the cross-entropy search (the first edition's gains); optuna: Optuna's "
                   "CMA-ES sampler, --trials x --seeds-per-trial (the second edition's; the ray extra); "
                   "gradient: Adam on the differentiable return of the JAX twin (geometric gains, the env "
                   "steps of the search; needs the jax extra)")  # fmt: skip
    p.add_argument("--iterations", type=_positive_int, default=16, help="CEM iterations (default 16)")
    p.add_argument("--population", type=_positive_int, default=None,
                   help="candidates per iteration (CEM: default 16; optuna: CMA-ES' population, default its "
                   "own 4 + 3 ln(dimension))")  # fmt: skip
    p.add_argument("--trials", type=_positive_int, default=32, help="optuna: gain sets tried (default 32)")
    p.add_argument("--seeds-per-trial", type=_positive_int, default=3,
                   help="optuna: training seeds (episodes) each gain set is scored on, the first of 0-7 "
                   "(default 3)")  # fmt: skip
    p.add_argument("--vehicle", default="odin",
                   help="odin (default: the AUV* envs, the table's top level) or bluerov2-heavy (the BlueROV2 "
                   "ids in thruster mode through the allocator; its own tables)")  # fmt: skip
    p.add_argument("--resume", action="store_true",
                   help="skip the entries --out already holds from this method at this budget")  # fmt: skip
    p.add_argument("--disturbances", default=None,
                   help="the world the gains are scored in: nominal (default, the shipped gains'), ocean-train "
                   "(thrusters with a 0.1 s lag among its parts) or any preset of auv_gym.disturbances; "
                   "recorded in each entry as its world")  # fmt: skip
    p.add_argument("--out", default=TUNE_OUT,
                   help=f"gains file to write or update (default {TUNE_OUT}; a new one starts from the "
                   "shipped table, by optuna empty). "
                   "The envs and geometric-tuned read the shipped auv_gym/tuned_gains.json: a maintainer "
                   "updates it by naming it, --out auv_gym/tuned_gains.json in a source checkout")  # fmt: skip
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("hyperparams", help="print or write the shipped rl-zoo3 hyperparameter file of an algorithm")
    p.add_argument("algo", choices=ALGO_CHOICES, help="the algorithm whose file to give")
    p.add_argument("--out", help="write it to this file (e.g. ppo.yml, for rl_zoo3's --conf-file)")
    p.set_defaults(func=cmd_hyperparams)

    p = sub.add_parser("reproduce", help="regenerate the thesis' figures and docs/thesis_reproduction.*",
                       description="Rerun the thesis' missions and its almost-global study and write the figures "
                       "(OUT/figures), OUT/thesis_reproduction.json and OUT/thesis_reproduction.md; several "
                       "minutes on 2 cores.")  # fmt: skip
    p.add_argument("--out", default="docs", help="output folder (default docs: the published page, in a checkout)")
    p.add_argument("--samples", type=_positive_int, default=1000,
                   help="random initial attitude errors of the almost-global study (default 1000)")  # fmt: skip
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="seed of those errors (default 0)")
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("quickstart", help="train PPO briefly on AUVHeave-v0 and compare it with the baselines",
                       description="Train PPO on AUVHeave-v0 (OUT/ppo), then compare it with open-loop, geometric "
                       "and geometric-tuned on the fixed evaluation seeds: the table, its JSON and figures in "
                       "OUT. About 2 minutes on 2 cores with the defaults.")  # fmt: skip
    p.add_argument("--timesteps", type=_positive_int, default=300_000, help="PPO's training steps (default 300000)")
    p.add_argument("--episodes", type=_positive_int, default=20, help="evaluation episodes (default 20)")
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="training seed (default 0)")
    p.add_argument("--out", default="runs/quickstart", help="output folder (default runs/quickstart)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_quickstart)

    p = sub.add_parser("basin", help="basin of attraction: converged fraction from N Haar-uniform initial attitudes",
                       description="Fly one policy from N Haar-uniform initial attitudes (the env's episode, nominal "
                       "world) and report the fraction that converges (attitude error < 0.05 rad held to the end), "
                       "the settling times, the worst initial angle that converges and a table by initial "
                       "angle (baselines/studies/basin.py).")  # fmt: skip
    p.add_argument("--policy", required=True,
                   help=f"{', '.join(BUILTIN)}, residual-random, residual-adversary or ALGO:RUN_FOLDER")  # fmt: skip
    p.add_argument("--env", default="AUVAttitudeGlobal-v0", help="env id (default AUVAttitudeGlobal-v0)")
    p.add_argument("--starts", type=_positive_int, default=1000, help="initial attitudes (default 1000)")
    p.add_argument("--seed", type=_nonnegative_int, default=1000, help="first seed: SEED..SEED+STARTS-1 (1000)")
    p.add_argument("--no-limits", action="store_true", help="actuator limits off (the model's 1e4 N / Nm range)")
    p.add_argument("--action-mode", choices=["residual", "certified"],
                   help="a residual policy's mode (residual-random, residual-adversary: default certified; a "
                   "residual agent: its own)")  # fmt: skip
    p.add_argument("--json", help="write the per-start results and summary here")
    p.set_defaults(func=cmd_basin)

    p = sub.add_parser("sweep", help="run a grid of training runs on Ray (resumable), then its results page",
                       description="Run or resume the sweep of SPEC (YAML; keys in docs/sweeps.md) on a local Ray "
                       "or a cluster: every run a Ray task, a folder per run under OUT, skipped when already done; "
                       "then OUT/summary.json, OUT/results.md and learning curves.")  # fmt: skip
    p.add_argument("spec", help="sweep spec (YAML), e.g. sweeps/smoke.yml")
    p.add_argument("--out", required=True, help="output directory (run folders, summary.json, results.md)")
    p.add_argument("--address", help="join a Ray cluster: auto, or ray://HOST:10001 (default: a local Ray)")
    p.add_argument("--max-concurrent", type=_positive_int, help="runs in flight at once (default: as CPUs allow)")
    p.add_argument("--num-cpus", type=_positive_int, help="CPUs of the local Ray (default: this machine's)")
    p.add_argument("--dry-run", action="store_true", help="print the grid and each run's status, start nothing")
    p.add_argument("--no-progress", action="store_true", help="no live progress bar")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("tune-rl", help="search RL hyperparameters on Ray Tune (Optuna sampler, ASHA)",
                       description="Search an algorithm's hyperparameters on one env: Optuna's TPE sampler, ASHA "
                       "early stopping, trials trained on a training seed and scored on validation seeds "
                       "500-509 (disjoint from the evaluation seeds 1000-1019); writes the best in rl-zoo3's "
                       "YAML format.")  # fmt: skip
    p.add_argument("--algo", choices=ALGO_CHOICES, required=True, help="the SB3 algorithm to tune")
    p.add_argument("--env", required=True, help="env id, e.g. AUVHeave-v0")
    p.add_argument("--trials", type=_positive_int, required=True, help="configurations to try")
    p.add_argument("--address", help="join a Ray cluster: auto, or ray://HOST:10001 (default: a local Ray)")
    p.add_argument("--timesteps", type=_positive_int, default=50_000, help="env steps per trial (default 50000)")
    p.add_argument("--out", help="rl-zoo3 YAML to write or update (default runs/tune-rl/ALGO[-residual].yml)")
    p.add_argument("--action-mode", choices=MODE_CHOICES, default="direct",
                   help="direct (default), residual, certified, thrusters or residual-thrusters")  # fmt: skip
    p.add_argument("--disturbances", default=None, help="training (and validation) world, e.g. ocean-train")
    p.add_argument("--duration", type=float, help="episode length in s, training and validation (default: the env's)")
    p.add_argument("--hyperparams", help="rl-zoo3 YAML the search starts from (default: the shipped one)")
    p.add_argument("--train-seed", type=_nonnegative_int, default=0, help="training seed of every trial (default 0)")
    p.add_argument("--reports", type=_positive_int, default=5, help="validation scores per trial, ASHA's rungs (5)")
    p.add_argument(
        "--seeds-per-trial",
        type=_positive_int,
        default=1,
        help="training runs per configuration, scored by their mean; above 1 no early stopping (1)",
    )
    p.add_argument("--max-concurrent", type=_positive_int, help="trials at once (default: as CPUs allow)")
    p.add_argument("--cpus", type=float, default=1.0, help="CPUs per trial (default 1)")
    p.add_argument("--num-cpus", type=_positive_int, help="CPUs of the local Ray (default: this machine's)")
    p.add_argument("--seed", type=_nonnegative_int, default=0, help="the sampler's seed (default 0)")
    p.set_defaults(func=cmd_tune_rl)
    return parser


FILE_OUT_COMMANDS = ("tune", "hyperparams", "tune-rl")
"""Commands whose ``--out`` is a file; for the others it is a folder. ``--json`` is always a file."""


def _nearest_existing(path: Path) -> Path:
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


def check_output_paths(args) -> None:
    """Raise ``ValueError`` naming the argument if an output file or folder of ``args`` cannot be
    written (a file where a folder is needed, or the reverse, or no write permission), so that a
    command fails before its work, not after it."""
    import os

    for name in ("json", "out"):
        value = getattr(args, name, None)
        if not value:
            continue
        path, flag = Path(value), f"--{name}"
        is_file = name == "json" or args.command in FILE_OUT_COMMANDS
        if is_file and path.is_dir():
            raise ValueError(f"{flag} {value}: is a folder, expected a file path")
        if not is_file and path.exists() and not path.is_dir():
            raise ValueError(f"{flag} {value}: is a file, expected a folder")
        base = _nearest_existing(path if path.is_dir() else path.parent)
        if not base.is_dir():
            raise ValueError(f"{flag} {value}: {base} is not a folder")
        if not os.access(base, os.W_OK | os.X_OK):
            raise ValueError(f"{flag} {value}: no permission to write in {base}")


def main(argv=None) -> int:
    """Run ``auv-gym`` with ``argv`` (default: the process's arguments); returns the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2, already printed on one line)
        return int(exc.code or 0)
    try:
        check_output_paths(args)
        args.func(args)
    except (ValueError, FileNotFoundError, json.JSONDecodeError) as exc:
        print(f"auv-gym: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
