"""Tune the geometric and PID gains on the SE(3) missions (training seeds only) and write
auv_gym/tuned_gains.json. The procedure is documented in baselines/tuning.py. About 6 minutes on 2 cores.

Usage: python scripts/tune_baselines.py [--missions heave,surge,survey] [--iterations 16] [--population 16]
"""

import argparse
import json

from auv_gym.control import TUNED_GAINS_FILE, tuned_table
from auv_gym.io import provenance, write_atomic
from baselines.tuning import TRAIN_SEEDS, tune_mission


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--missions", default="heave,surge,survey")
    parser.add_argument("--controllers", default="geometric,pid")
    parser.add_argument("--iterations", type=int, default=16)
    parser.add_argument("--population", type=int, default=16)
    parser.add_argument("--out", default=str(TUNED_GAINS_FILE))
    args = parser.parse_args()
    table = tuned_table()
    for controller in args.controllers.split(","):
        for mission in args.missions.split(","):
            result = tune_mission(mission, controller, iterations=args.iterations, population=args.population)
            table.setdefault(controller, {})[mission] = result
            table["procedure"] = (
                "cross-entropy method in log-gain space on the mean env return over training seeds "
                f"{list(TRAIN_SEEDS)} (see baselines/tuning.py)"
            )
            table["provenance"] = provenance(seeds=list(TRAIN_SEEDS))
            write_atomic(args.out, json.dumps(table, indent=2) + "\n")  # after each mission: resumable
            print(f"{controller} {mission}: {result['start_mean_return']:.2f} -> {result['train_mean_return']:.2f}")


if __name__ == "__main__":
    main()
