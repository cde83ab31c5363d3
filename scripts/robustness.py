"""Robustness curves: return and RMS position error against the severity of the "ocean" world.

Every baseline (and any trained agent given by its spec; ``{env}`` in a spec stands for the env id) on
the three SE(3) missions, at severities 0, 0.5, 1, 1.5 and 2, 20 evaluation seeds (1000-1019) per
level; writes docs/results/robustness/ (robustness.json, robustness.md, one figure per mission). See
baselines/harness/robustness.py.

Usage:
    python scripts/robustness.py                                  # the baselines (a few minutes)
    python scripts/robustness.py --policies geometric,ppo:runs/heave/ppo_s0 --envs AUVHeave-v0
    python scripts/robustness.py --agents                         # the baselines and the shipped agents
"""

from __future__ import annotations

import argparse
import sys

from baselines.harness.robustness import BASELINES, ENVS, SEVERITIES, robustness

SHIPPED_AGENTS = (
    "ppo=ppo:agents/ppo/direct/{env}/seed*",
    "ppo [ocean-train]=ppo:agents/ppo/direct/{env}/ocean-train/seed*",
    "ppo-residual=ppo:agents/ppo/residual/{env}/seed*",
    "sac-residual=sac:agents/sac/residual/{env}/seed*",
)
"""The shipped agents ``--agents`` adds (each label pools its five training seeds): the best direct
agent of the comparison, trained in either world, and the two residual agents. The paths are the
repository's (run from its root, as ``--out``'s default is), so the JSON records no machine's path."""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--policies", default=",".join(BASELINES), help="comma-separated specs (auv-gym compare's)")
    parser.add_argument("--envs", default=",".join(ENVS), help="comma-separated env ids")
    parser.add_argument("--severities", default=",".join(f"{s:g}" for s in SEVERITIES))
    parser.add_argument("--world", default="ocean", help="the preset whose ranges are scaled (default ocean)")
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes per level (default 20)")
    parser.add_argument("--seed", type=int, default=1000, help="first evaluation seed (default 1000)")
    parser.add_argument("--agents", action="store_true", help="add the shipped agents (SHIPPED_AGENTS)")
    parser.add_argument("--out", default="docs/results/robustness")
    args = parser.parse_args(argv)
    try:
        if args.episodes < 1 or args.seed < 0:
            raise ValueError(f"--episodes must be >= 1 and --seed >= 0, got {args.episodes} and {args.seed}")
        severities = [float(s) for s in args.severities.split(",") if s.strip()]
        policies = [s.strip() for s in args.policies.split(",") if s.strip()] + list(SHIPPED_AGENTS * args.agents)
        robustness(policies,
                   [e.strip() for e in args.envs.split(",") if e.strip()], severities,
                   range(args.seed, args.seed + args.episodes), args.world, args.out)  # fmt: skip
    except ValueError as exc:
        print(f"robustness: error: {exc}", file=sys.stderr)
        return 2
    print(f"JSON, table and figures in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
