"""Share of a training epoch's wall time spent in selection (issue 3, acceptance 2).

    .venv/bin/python bench/selection_fraction.py [--cycles 10] [--test-rollouts 2] [--method cher]

One epoch of ``HandReach-v3`` at 20 workers (by default), through the learner itself:
the learner reports ``select/time_s`` (wall time inside its sampler calls — candidate
draw, relabelling, selection and reward recomputation, normaliser samples included,
so it over-counts the selector alone) and ``epoch_time_s`` (rollouts, selection,
updates, test rollouts). The fraction is their ratio. Cycles and test rollouts are
reduced from the paper's 50 and 10 in the same 1 : 5 proportion, so the per-epoch mix of
work is the paper's. The compiled selector is loaded (or compiled, on a fresh machine)
before the epoch starts and that time is printed on its own. The last line is
``selection_fraction <f>``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.yamlutil import unflatten
from cher_sweep.learner.selection.cher import cher_select, greedy_uniforms
from cher_sweep.learner.train import run_training


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    ap.add_argument("--env", default="HandReach-v3")
    ap.add_argument("--method", default="cher", help="cher, cher@paper, herebp, her")
    ap.add_argument("--workers", type=int, default=20)
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--test-rollouts", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()

    t = time.perf_counter()
    rng = np.random.default_rng(0)
    X = rng.random((2, 128, 15))
    cher_select(X, X, X, greedy_uniforms(rng, 2, 128, 64, 3), k=64, m=3, lam=1.0)
    print(f"selector compile/cache load before the epoch: {time.perf_counter() - t:.2f} s")

    method, _, variant = a.method.partition("@")
    d = {"env": a.env, "method": method, "workers": a.workers, "epochs": 1, "cycles": a.cycles,
         "test_rollouts": a.test_rollouts, "seed": a.seed}
    if variant:
        d["cher.variant"] = variant
    (res,) = run_training(TrainConfig.from_dict(unflatten(d)))
    sel, ep = res[M.SELECT_TIME_S], res[M.EPOCH_TIME_S]
    print(f"{a.env} {a.method} workers={a.workers} cycles={a.cycles} test_rollouts={a.test_rollouts}: "
          f"{M.SELECT_TIME_S} {sel:.2f} s of {M.EPOCH_TIME_S} {ep:.2f} s")
    print(f"selection_fraction {sel / ep:.3f}")


if __name__ == "__main__":
    main()
