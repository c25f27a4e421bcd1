"""Trial scaling on this machine, and what the sweep layer costs: equal budgets throughout.

    .venv/bin/python bench/scaling.py [--env FetchReach-v4] [--method her] [--epochs 2] [--cycles 10] [--repeats 2]

Each bare "trial" is a separate process running real Learner epochs (one torch thread, as under
Tune's one CPU per trial), laptop-scale budget unless overridden; seeds 0 and 1.
  alone   env-step throughput (training steps/s) of one trial running by itself
  pair    summed throughput of two trials running at once: steps of both / the pair's wall time
          (learners are built first and released together by a barrier: imports not timed)
  ratio   pair / alone; 2.0 is perfect scaling on 2 cores (this measures the machine)
  tune    the same pair of trials as a two-trial sweep, `python -m cher_sweep.run` on a local
          2-CPU Ray: its whole wall time (Ray start, trial actors, checkpoints, the closing table)
          against the bare pair's whole wall time (process start, imports, learners, training)
Rounds alternate alone, pair, tune, …; the median per arm is used. The last lines are
`scaling <ratio>x` and `tune_overhead <r>` (target ≤ 1.1). Other load on the machine lowers both.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _trial(cfg_dict: dict, barrier, out) -> None:
    from cher_sweep.config import TrainConfig
    from cher_sweep.learner.train import Learner, train_epoch

    learner = Learner(TrainConfig.from_dict(cfg_dict))
    barrier.wait()
    t0 = time.perf_counter()
    steps = 0
    for _ in range(learner.cfg.epochs):
        res = train_epoch(learner)
        steps = res["env_steps"]
    out.put((t0, time.perf_counter(), steps))


def run(cfg_dict: dict, n: int) -> tuple[float, float]:
    """(training env steps per second of n trials at once, summed; whole wall seconds, spawn to join)."""
    w0 = time.perf_counter()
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
    return sum(r[2] for r in res) / (end - start), time.perf_counter() - w0


def tune_pair(cfg_dict: dict, workdir: Path) -> float:
    """Whole wall seconds of the same two trials (seeds 0, 1) as a sweep through cher_sweep.run."""
    spec = workdir / "scaling_pair.yaml"
    base = {k: v for k, v in cfg_dict.items() if k != "scale"}
    # JSON is YAML: the spec the CLI reads.
    spec.write_text(json.dumps({"name": "scaling_pair", "description": "bench/scaling.py: two trials",
                                "scale": cfg_dict["scale"], "base": base, "seeds": [0, 1]}))
    env = dict(os.environ, RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "cher_sweep.run", str(spec), "--storage", str(workdir / "results"),
                        "--num-cpus", "2", "--verbose", "0", "--overwrite"], cwd=ROOT, env=env,
                       capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"cher_sweep.run exited with {r.returncode}:\n{r.stderr[-2000:]}")
    return wall


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False)
    ap.add_argument("--env", default="FetchReach-v4")
    ap.add_argument("--method", default="her")
    ap.add_argument("--epochs", type=int, default=2)
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=2)
    a = ap.parse_args()
    cfg = {"env": a.env, "method": a.method, "scale": "laptop", "epochs": a.epochs, "cycles": a.cycles}
    print(f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.2f} at start; "
          f"{a.env} {a.method}, {a.epochs} epochs x {a.cycles} cycles per trial")
    alone, pair, pair_wall, tune_wall = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.repeats):
            alone.append(run(cfg, 1)[0])
            sps, wall = run(cfg, 2)
            pair.append(sps)
            pair_wall.append(wall)
            tune_wall.append(tune_pair(cfg, Path(tmp)))
            print(f"round {r}: alone {alone[-1]:7.0f} steps/s   pair {pair[-1]:7.0f} steps/s   "
                  f"ratio {pair[-1] / alone[-1]:.2f}   pair wall {pair_wall[-1]:.1f} s   "
                  f"tune wall {tune_wall[-1]:.1f} s   overhead {tune_wall[-1] / pair_wall[-1]:.2f}", flush=True)
    a1, a2 = statistics.median(alone), statistics.median(pair)
    pw, tw = statistics.median(pair_wall), statistics.median(tune_wall)
    print(f"alone {a1:.0f} steps/s, pair {a2:.0f} steps/s; pair wall {pw:.1f} s, tune wall {tw:.1f} s; "
          f"load average {os.getloadavg()[0]:.2f} at end")
    print(f"scaling {a2 / a1:.2f}x")
    print(f"tune_overhead {tw / pw:.2f}")


if __name__ == "__main__":
    main()
