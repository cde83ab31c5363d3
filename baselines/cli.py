"""The ``auv-gym`` command line: train, evaluate, compare, tune, reproduce, quickstart.

Every subcommand has ``--help``. Errors print one line (``auv-gym: error: ...``) and exit with 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _seeds(first: int, episodes: int) -> list[int]:
    if episodes < 1:
        raise ValueError(f"--episodes must be >= 1, got {episodes}")
    return list(range(first, first + episodes))


def _positive_int(text: str) -> int:
    try:
        value = int(float(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def cmd_train(args) -> None:
    from baselines.training import train

    options = {"action_mode": args.action_mode} if args.action_mode != "direct" else {}
    if args.disturbances not in (None, "nominal"):
        options["disturbances"] = args.disturbances
    out = args.out or f"runs/{args.env}_{args.algo}{'_residual' if args.action_mode == 'residual' else ''}_s{args.seed}"
    config = train(args.algo, args.env, args.timesteps, args.seed, args.n_envs, out, options, args.hyperparams,
                   args.tensorboard, progress_bar=not args.no_progress)  # fmt: skip
    print(f"trained {config['algo']} on {config['env']} for {config['timesteps']} steps in "
          f"{config['wall_time_s']:.0f} s ({config['steps_per_s']:.0f} steps/s): {out}")  # fmt: skip


def cmd_evaluate(args) -> None:
    from auv_gym.io import provenance, write_json_atomic
    from baselines.compare import evaluate_spec

    seeds = _seeds(args.seed, args.episodes)
    result = evaluate_spec(args.policy, args.env, seeds, extra_options=_disturbance_options(args))
    s = result["summary"]
    print(f"{result['label']} on {args.env}, {s['episodes']} episodes:")
    for key, value in s.items():
        if isinstance(value, dict):
            print(f"  {key:22s} mean {value['mean']:.4g}  std {value['std']:.4g}  worst-10% {value['cvar10']:.4g}")
        elif key != "episodes":
            print(f"  {key:22s} {value:.3f}")
    if args.json:
        payload = {"env": args.env, "policy": args.policy, "seeds": seeds, "summary": s,
                   "episodes": {k: v.tolist() for k, v in result["episodes"].items()},
                   "provenance": provenance(seeds)}  # fmt: skip
        write_json_atomic(args.json, payload)


def cmd_compare(args) -> None:
    from baselines.compare import compare

    specs = [s.strip() for s in args.policies.split(",") if s.strip()]
    result = compare(args.env, specs, _seeds(args.seed, args.episodes), args.out, _disturbance_options(args))
    print(result["table"])
    print(f"table, JSON and figures in {args.out}")


def cmd_tune(args) -> None:
    import runpy

    sys.argv = ["tune_baselines.py", *args.rest]
    runpy.run_path(str(Path(__file__).resolve().parent.parent / "scripts" / "tune_baselines.py"), run_name="__main__")


def cmd_reproduce(args) -> None:
    from baselines.reproduction import reproduce

    reproduce(args.out, n_samples=args.samples, seed=args.seed)


def cmd_quickstart(args) -> None:
    """Train PPO briefly on AUVHeave-v0, then compare it with the geometric and open-loop baselines."""
    from baselines.compare import compare
    from baselines.training import train

    start = time.time()
    run = Path(args.out) / "ppo"
    print(f"[1/2] training PPO on AUVHeave-v0 for {args.timesteps} steps (a few minutes)")
    train("ppo", "AUVHeave-v0", args.timesteps, args.seed, None, run, progress_bar=not args.no_progress)
    print("[2/2] comparing on 20 fixed evaluation seeds")
    specs = ["open-loop", "geometric", "geometric-tuned", f"ppo:{run}"]
    result = compare("AUVHeave-v0", specs, _seeds(1000, args.episodes), args.out)
    print(result["table"])
    print(f"done in {time.time() - start:.0f} s; table, JSON and figures in {args.out}")


def _disturbance_options(args) -> dict:
    return {} if args.disturbances in (None, "none") else {"disturbances": args.disturbances}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="auv-gym", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("train", help="train an SB3 agent (VecNormalize, periodic evaluation, checkpoints)")
    p.add_argument("--algo", choices=["ppo", "sac", "td3"], default="ppo")
    p.add_argument("--env", required=True, help="env id, e.g. AUVHeave-v0")
    p.add_argument("--timesteps", type=_positive_int, help="default: the YAML's n_timesteps")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--n-envs", type=_positive_int, help="default: the YAML's n_envs")
    p.add_argument("--out", help="run folder (default runs/ENV_ALGO_sSEED)")
    p.add_argument("--action-mode", choices=["direct", "residual"], default="direct",
                   help="residual: the action is added to the geometric controller's output")  # fmt: skip
    p.add_argument("--disturbances", default=None, help="train in a disturbed world: ocean-train (or ocean)")
    p.add_argument("--hyperparams", help="rl-zoo3-format YAML (default auv_gym/hyperparams/ALGO.yml)")
    p.add_argument("--tensorboard", action="store_true", help="log to OUT/tensorboard")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    for name, func, help_text in (("evaluate", cmd_evaluate, "evaluate one policy on fixed seeds"),
                                  ("compare", cmd_compare, "compare policies: table, JSON and plots")):  # fmt: skip
        p = sub.add_parser(name, help=help_text)
        p.add_argument("--env", required=True)
        if name == "evaluate":
            p.add_argument("--policy", required=True, help="open-loop, pid, geometric, geometric-tuned, ppo:PATH, PATH")
            p.add_argument("--json", help="write the per-episode metrics and summary here")
        else:
            p.add_argument("--policies", required=True, help="comma-separated, e.g. geometric,open-loop,pid,ppo:PATH")
            p.add_argument("--out", default="runs/compare")
        p.add_argument("--episodes", type=int, default=20)
        p.add_argument("--seed", type=int, default=1000, help="first evaluation seed (seeds SEED..SEED+EPISODES-1)")
        p.add_argument("--disturbances", default=None,
                       help="nominal (default), ocean or ocean-train: see auv_gym/disturbances.py")  # fmt: skip
        p.set_defaults(func=func)

    p = sub.add_parser("tune", help="tune the geometric and PID gains (scripts/tune_baselines.py)")
    p.add_argument("rest", nargs=argparse.REMAINDER)
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("reproduce", help="regenerate the thesis' figures and docs/thesis_reproduction.*")
    p.add_argument("--out", default="docs")
    p.add_argument("--samples", type=_positive_int, default=1000)
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_reproduce)

    p = sub.add_parser("quickstart", help="train PPO briefly on AUVHeave-v0 and compare it with the baselines")
    p.add_argument("--timesteps", type=_positive_int, default=300_000)
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/quickstart")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_quickstart)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        args.func(args)
    except (ValueError, FileNotFoundError, json.JSONDecodeError) as exc:
        print(f"auv-gym: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
