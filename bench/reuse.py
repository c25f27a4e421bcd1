"""What reusing trial actors saves on a sweep of many short trials: equal sweeps, side by side.

    .venv/bin/python bench/reuse.py [--trials 12] [--epochs 2] [--cycles 2] [--repeats 3]

Both arms run the same grid sweep, `python -m cher_sweep.run` on a local 2-CPU Ray (HER on
FetchReach-v4, laptop budget with --epochs/--cycles, seeds 0..trials-1), whole wall time from
process start to exit:
  fresh   --fresh-actors: a new process per trial (imports torch, MuJoCo, gymnasium-robotics,
          builds its envs)
  reused  the default: a finished trial's actor runs the next trial
Rounds alternate fresh, reused, …; medians per arm. The last line is `reuse_speedup <r>x`
(fresh / reused). Other load on the machine adds noise to both.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def sweep(spec: Path, storage: str, fresh: bool) -> float:
    cmd = [sys.executable, "-m", "cher_sweep.run", str(spec), "--storage", storage, "--verbose", "0",
           "--num-cpus", "2", "--overwrite"] + (["--fresh-actors"] if fresh else [])
    t0 = time.perf_counter()
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"sweep failed ({r.returncode}):\n{r.stderr[-3000:]}")
    return wall


def main() -> None:
    p = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=12)
    p.add_argument("--epochs", type=int, default=2)
    p.add_argument("--cycles", type=int, default=2)
    p.add_argument("--repeats", type=int, default=3)
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec = Path(tmp) / "reuse_bench.yaml"
        spec.write_text(f"name: reuse_bench\nscale: laptop\nbase: {{env: FetchReach-v4, method: her, "
                        f"epochs: {a.epochs}, cycles: {a.cycles}}}\nseeds: {a.trials}\n")
        walls: dict[str, list[float]] = {"fresh": [], "reused": []}
        for i in range(a.repeats):
            for arm in ("fresh", "reused"):
                w = sweep(spec, str(Path(tmp) / "results"), fresh=arm == "fresh")
                walls[arm].append(w)
                print(f"round {i + 1} {arm:6s} {w:6.1f} s", flush=True)
    med = {k: statistics.median(v) for k, v in walls.items()}
    for k, v in walls.items():
        print(f"{k:6s} min {min(v):.1f}  median {med[k]:.1f}  max {max(v):.1f} s  ({a.trials} trials)")
    print(f"per trial saved {(med['fresh'] - med['reused']) / a.trials * 2:.2f} core-s (2 trials at once)")
    print(f"reuse_speedup {med['fresh'] / med['reused']:.2f}x")


if __name__ == "__main__":
    main()
