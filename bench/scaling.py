"""Trial scaling on this machine: one trial alone vs two at once, equal budgets.

    .venv/bin/python bench/scaling.py [--env FetchReach-v4] [--method her] [--epochs 2] [--cycles 10] [--repeats 2]

Each "trial" is a separate process running real Learner epochs (one torch thread, as under
Tune's one CPU per trial), laptop-scale budget unless overridden. Learners are built first
and released together by a barrier, so imports and env construction are not timed.
  alone   env-step throughput (training steps/s) of one trial running by itself
  pair    summed throughput of two trials running at once: steps of both / the pair's wall time
  ratio   pair / alone; 2.0 is perfect scaling on 2 cores
Rounds alternate alone, pair, alone, pair, …; the median per arm is used. The last line is
`scaling <ratio>x`. Target ≥ 1.8 on 2 otherwise idle CPUs; other load on the machine lowers it.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import statistics
import time


def _trial(cfg_dict: dict, barrier, out) -> None:
    from cher_sweep.config import TrainConfig
    from cher_sweep.train import Learner, train_epoch

    learner = Learner(TrainConfig.from_dict(cfg_dict))
    barrier.wait()
    t0 = time.perf_counter()
    steps = 0
    for _ in range(learner.cfg.epochs):
        res = train_epoch(learner)
        steps = res["env_steps"]
    out.put((t0, time.perf_counter(), steps))


def run(cfg_dict: dict, n: int) -> float:
    """Training env steps per second of n trials at once, summed."""
    ctx = mp.get_context("spawn")
    barrier, out = ctx.Barrier(n), ctx.Queue()
    procs = [ctx.Process(target=_trial, args=(dict(cfg_dict, seed=i), barrier, out)) for i in range(n)]
    for p in procs:
        p.start()
    res = [out.get() for _ in procs]
    for p in procs:
        p.join()
        if p.exitcode:
            raise SystemExit(f"trial process exited with {p.exitcode}")
    start, end = min(r[0] for r in res), max(r[1] for r in res)
    return sum(r[2] for r in res) / (end - start)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--env", default="FetchReach-v4")
    ap.add_argument("--method", default="her")
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args()
    cfg = {"env": a.env, "method": a.method, "scale": "laptop", "epochs": a.epochs, "cycles": a.cycles}
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; "
          f"{a.env} {a.method}, {a.epochs} epochs x {a.cycles} cycles per trial")
    alone, pair = [], []
    for r in range(a.repeats):
        alone.append(run(cfg, 1))
        pair.append(run(cfg, 2))
        print(f"round {r}: alone {alone[-1]:7.0f} steps/s   pair {pair[-1]:7.0f} steps/s   "
              f"ratio {pair[-1] / alone[-1]:.2f}", flush=True)
    a1, a2 = statistics.median(alone), statistics.median(pair)
    print(f"alone {a1:.0f} steps/s, pair {a2:.0f} steps/s; load average {os.getloadavg()[0]:.2f} at end")
    print(f"scaling {a2 / a1:.2f}x")


if __name__ == "__main__":
    main()
