"""Milliseconds per CHER selection: plain loops as the authors wrote them vs. the batched kernel.

    .venv/bin/python bench/selection.py [--quick]

Side by side in one run, for |B| ∈ {128, 1024, 8192} with k = |B|/2, m = 3, workers 1 and 20:
  (a) ``tests/oracles/selection_loops.authors_loop_select``: the reference's structure (kd-tree
      1-NN graph, full-scan ``fa`` over numpy arrays, a numpy norm per evaluation),
      one worker after another; "(a) lists" is the same loop over Python lists;
  (b) ``cher_sweep.learner.selection.cher.cher_select``: all workers in one call, graph included.
Both consume the same uniforms and their selections are checked to be identical.
Times are medians; (a) at 1024 runs few repetitions and is skipped at 8192 (minutes).
The paper variant's kernel (K = ⌈log2 |B|⌉ with self-similarity, RBF proximity,
clean greedy) is timed too. The last line is the speedup of (b) over (a) at |B| = 128,
20 workers: the loop's time for all 20 selections over the kernel's one call.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
# The authors-style loop is a test oracle and lives with the tests (tests/oracles/); tests/ is on
# sys.path under pytest, so here too, to import it by the same name.
sys.path.insert(0, str(ROOT / "tests"))
from oracles.selection_loops import authors_loop_select  # noqa: E402

from cher_sweep.learner.selection.cher import cher_select, greedy_uniforms  # noqa: E402


def candidates(rng: np.random.Generator, W: int, C: int):
    """FetchReach-like goals: points in a 0.3 m box, achieved goals a few cm away."""
    X = 1.0 + 0.3 * rng.random((W, C, 3))
    Y = X + 0.03 * rng.normal(size=X.shape)
    D = 1.0 + 0.3 * rng.random((W, C, 3))
    return X, Y, D


def median_ms(f, reps: int) -> float:
    ts = []
    for _ in range(reps):
        t = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t)
    return 1e3 * float(np.median(ts))


def main() -> None:
    ap = argparse.ArgumentParser(allow_abbrev=False, description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repetitions, skip (a) above |B| = 128")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'|B|':>5} {'k':>5} {'W':>3}  {'(a) loop':>10} {'(a) lists':>10} {'(b) kernel':>10} {'(a)/(b)':>8}"
          f" {'paper (b)':>10}  same")
    speedup = math.nan
    for C in (128, 1024, 8192):
        k, m = C // 2, 3
        for W in (1, 20):
            X, Y, D = candidates(rng, W, C)
            u = greedy_uniforms(rng, W, C, k, m)
            kern = lambda: cher_select(X, Y, D, u, k=k, m=m, lam=1.0)  # noqa: E731
            paper = lambda: cher_select(X, Y, D, u, k=k, m=m, lam=1.0, graph_k=math.ceil(math.log2(C)),  # noqa: E731
                                        self_similarity=True, proximity_mode="rbf_to_desired",
                                        coverage_quirk=False)
            reps_b = {128: 50, 1024: 10, 8192: 3}[C] if not args.quick else 3
            b = median_ms(kern, reps_b)
            pb = median_ms(paper, reps_b)
            run_a = C == 128 or (C == 1024 and not args.quick)
            if run_a:
                loop = lambda ns: [authors_loop_select(X[w], Y[w], u[:, w], k=k, m=m, lam=1.0,  # noqa: E731
                                                       numpy_scalars=ns) for w in range(W)]
                reps_a = (5 if W == 1 else 3) if C == 128 else 1
                if args.quick:
                    reps_a = 1
                a = median_ms(lambda: loop(True), reps_a)
                al = median_ms(lambda: loop(False), reps_a)
                same = np.array_equal(np.array(loop(False)), kern()[0])
                ratio = a / b
                print(f"{C:>5} {k:>5} {W:>3}  {a:>10.2f} {al:>10.2f} {b:>10.3f} {ratio:>7.0f}x {pb:>10.3f}  {same}")
                if C == 128 and W == 20:
                    speedup = ratio
            else:
                print(f"{C:>5} {k:>5} {W:>3}  {'skipped':>10} {'skipped':>10} {b:>10.3f} {'':>8} {pb:>10.3f}")
    print(f"speedup {speedup:.0f}x")


if __name__ == "__main__":
    main()
