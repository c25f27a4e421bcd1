"""Learning check across seeds: median test success per epoch and epochs to reach a threshold.

    .venv/bin/python bench/learning.py --methods her ddpg --seeds 0 1 2 3 4 --epochs 5 --set cycles=10

Prints, per method, the median test success over seeds at each epoch, the env steps at
that epoch, and each seed's first epoch with test success ≥ --threshold (— if never).
"""

from __future__ import annotations

import argparse
import statistics

import yaml

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.yamlutil import unflatten
from cher_sweep.learner.train import run_training


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False)
    ap.add_argument("--env", default="FetchReach-v4")
    ap.add_argument("--methods", nargs="+", default=["her", "ddpg"])
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--epochs", type=int, default=5)
    ap.add_argument("--threshold", type=float, default=0.9)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="config override; a method-specific one as METHOD:KEY=VALUE")
    a = ap.parse_args()
    for method in a.methods:
        spec = method.split("@")  # e.g. cher@paper → cher.variant=paper
        d = {"env": a.env, "method": spec[0], "epochs": a.epochs}
        if len(spec) > 1:
            d["cher.variant"] = spec[1]
        for kv in a.set:
            target, _, kv = kv.rpartition(":")
            if target and target != method:
                continue
            k, v = kv.split("=", 1)
            d[k] = yaml.safe_load(v)
        curves, firsts, steps = [], [], []
        for seed in a.seeds:
            h = run_training(TrainConfig.from_dict(unflatten({**d, "seed": seed})))
            c = [r[M.TEST_SUCCESS] for r in h]
            curves.append(c)
            steps = [r[M.ENV_STEPS] for r in h]
            firsts.append(next((r[M.EPOCH] for r in h if r[M.TEST_SUCCESS] >= a.threshold), None))
        med = [statistics.median(x) for x in zip(*curves)]
        print(f"{method:12s} median test success by epoch: " + " ".join(f"{m:.2f}" for m in med))
        print(f"{'':12s} env steps by epoch:            " + " ".join(str(s) for s in steps))
        print(f"{'':12s} first epoch ≥ {a.threshold} per seed {a.seeds}: "
              + " ".join("—" if f is None else str(f) for f in firsts), flush=True)


if __name__ == "__main__":
    main()
