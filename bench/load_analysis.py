"""How long analysis.load takes on a big sweep: 1,000 trials × 50 epochs of synthetic Tune output.

    .venv/bin/python bench/load_analysis.py [--trials 1000] [--epochs 50] [--dir /tmp/x]

Writes the folder once (not timed; reused when --dir already holds it), then times
``load_sweeps`` (cold file cache not forced) and the tables on top. Target: load < 10 s.
Last line: ``load <seconds>s``.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from analysis.curves import config_curves  # noqa: E402
from analysis.load import load_sweeps  # noqa: E402
from analysis.synthetic import TrialSpec, make_sweep  # noqa: E402
from analysis.tables import summarize  # noqa: E402

ENVS = ("FetchReach-v4", "HandReach-v3", "HandManipulateBlockRotateXYZ-v1", "HandManipulateEggFull-v1",
        "HandManipulatePenRotate-v1")


def main() -> None:
    p = argparse.ArgumentParser(allow_abbrev=False)
    p.add_argument("--trials", type=int, default=1000)
    p.add_argument("--epochs", type=int, default=50)
    p.add_argument("--dir", default=None, help="where to write the sweep (default: a temp dir, removed after)")
    a = p.parse_args()
    root = Path(a.dir) if a.dir else Path(tempfile.mkdtemp(prefix="load_bench_"))
    name = f"bench_{a.trials}x{a.epochs}"
    sweep = root / name
    try:
        if not (sweep / "sweep.json").exists():
            t0 = time.perf_counter()
            # A grid sweep, one seed per trial: 5 envs × (HER + CHER at 4 λ0 values) × trials/25 seeds.
            configs = [("her", {})] + [("cher", {"lambda0": v}) for v in (0.0, 0.5, 1.0, 2.0)]
            trials = [TrialSpec(env=ENVS[i % 5], method=configs[(i // 5) % 5][0], cher=configs[(i // 5) % 5][1],
                                seeds=(i // 25,)) for i in range(a.trials)]
            make_sweep(root, name, trials, epochs=a.epochs)
            print(f"wrote {a.trials} trials × {a.epochs} epochs in {time.perf_counter() - t0:.1f}s: {sweep}")
        t0 = time.perf_counter()
        res = load_sweeps(sweep)
        t_load = time.perf_counter() - t0
        t0 = time.perf_counter()
        s = summarize(config_curves(res.frame, config_columns=res.config_columns))
        t_tab = time.perf_counter() - t0
        print(f"rows {len(res.frame)}, columns {res.frame.shape[1]}, configurations {len(s)}")
        print(f"tables {t_tab:.2f}s")
        print(f"load {t_load:.2f}s")
    finally:
        if not a.dir:
            shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
