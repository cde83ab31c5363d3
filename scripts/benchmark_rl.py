"""The RL benchmark behind docs/results.md: train PPO and residual PPO (several seeds) on the SE(3)
missions, then compare every policy on the fixed evaluation seeds.

Usage:
  python scripts/benchmark_rl.py train   [--missions heave,surge,survey] [--seeds 0,1,2] [--timesteps 300000]
                                         [--modes direct,residual] [--out runs/benchmark]
  python scripts/benchmark_rl.py train --missions heave --train-disturbances ocean-train
  python scripts/benchmark_rl.py compare [--missions ...] [--out runs/benchmark] [--disturbances nominal]

Finished runs (a config.json in the run folder) are skipped, so an interrupted benchmark resumes.
"""

import argparse
from pathlib import Path

from auv_gym.envs.registry import ENV_IDS
from baselines.harness.compare import compare
from baselines.harness.training import train


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("stage", choices=["train", "compare"])
    parser.add_argument("--missions", default="heave,surge,survey")
    parser.add_argument("--seeds", default="0,1,2")
    parser.add_argument("--timesteps", type=int, default=300_000)
    parser.add_argument("--modes", default="direct,residual")
    parser.add_argument("--out", default="runs/benchmark")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--disturbances", default="nominal", help="nominal, ocean or ocean-train (compare stage)")
    parser.add_argument("--train-disturbances", default="nominal", help="world the agents train in (train stage)")
    args = parser.parse_args()
    out = Path(args.out)
    for mission in args.missions.split(","):
        env_id = ENV_IDS[mission]
        if args.stage == "train":
            for mode in args.modes.split(","):
                for seed in map(int, args.seeds.split(",")):
                    world = "" if args.train_disturbances == "nominal" else f"_{args.train_disturbances}"
                    run = out / env_id / f"ppo_{mode}{world}_s{seed}"
                    if (run / "config.json").exists():
                        print(f"skip {run} (done)")
                        continue
                    options = {"action_mode": "residual"} if mode == "residual" else {}
                    if world:
                        options["disturbances"] = args.train_disturbances
                    config = train("ppo", env_id, args.timesteps, seed, None, run, options, progress_bar=False)
                    print(f"{run}: {config['timesteps']} steps in {config['wall_time_s']:.0f} s", flush=True)
        else:
            specs = [
                "open-loop",
                "pid",
                "geometric",
                "geometric-tuned",
                f"PPO=ppo:{out / env_id}/ppo_direct_s*",
                f"residual PPO=ppo:{out / env_id}/ppo_residual_s*",
            ]
            for mode, label in (("direct", "PPO"), ("residual", "residual PPO")):  # agents trained in ocean-train
                if list((out / env_id).glob(f"ppo_{mode}_ocean-train_s*")):
                    specs.append(f"{label} (ocean-train)=ppo:{out / env_id}/ppo_{mode}_ocean-train_s*")
            extra = {} if args.disturbances == "nominal" else {"disturbances": args.disturbances}
            seeds = list(range(1000, 1000 + args.episodes))
            result = compare(env_id, specs, seeds, out / f"compare_{args.disturbances}", extra)
            print(result["table"], flush=True)


if __name__ == "__main__":
    main()
