"""Regenerate the thesis' Figures 1-23, docs/thesis_reproduction.md and .json (a few minutes).

Usage: python scripts/reproduce_thesis.py [--out docs] [--samples 1000] [--seed 0]
"""

import argparse

from baselines.harness.reproduction import reproduce


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="docs", help="output folder (figures go to OUT/figures)")
    parser.add_argument(
        "--samples", type=int, default=1000, help="random initial attitudes for the almost-global study"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.samples < 1:
        parser.error("--samples must be >= 1")
    reproduce(args.out, n_samples=args.samples, seed=args.seed)


if __name__ == "__main__":
    main()
