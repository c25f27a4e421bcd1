"""Seeds per decision: the paired sequential design against the unpaired one and against fixed designs.

    .venv/bin/python bench/paired.py [--plans 2000] [--power 0.8] [--seed 0]

On the committed pairs of three plans — ``fig4_fetchreach`` (λ0 = 1 vs λ0 = 0), ``fig5_fetchreach`` (the
curriculum vs fixed λ = 0) and ``fig3_handreach`` (CHER vs HER), AUC, the seeds both arms ran — seed pairs
are resampled with replacement (a pair stays a pair, so the arms' correlation is kept). Side by side in
one run, one check at α = 0.05, two-sided, 3 looks of equal size (O'Brien–Fleming-type spending):

  paired sequential    the signed-rank test on X − Y per look, z from its exact p (``analysis.paired``,
                       as ``analysis.paired_look`` tests a plan's check)
  unpaired sequential  the Mann–Whitney z of the two arms per look (``analysis.sequential``, as the
                       unpaired plans test)
  paired / unpaired fixed   one test at n seeds per arm

For each design the smallest look size (or n) whose power (separations in the observed direction)
reaches ``--power`` is found by bisection, and the table gives its E[seeds per arm] (sequential: the
mean over plans of the seeds trained when the check stopped) and the ratio paired / unpaired. The null's
error of each sequential design (the pairs with their labels flipped at random) is printed beside it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from analysis import plan_runs as R
from analysis import paired as P  # noqa: E402
from analysis import sequential as S  # noqa: E402
from analysis import decide as D  # noqa: E402
from analysis import plan_specs as PS  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CHECKS = (("fig4_fetchreach", "lambda0_1", "lambda0_0"), ("fig5_fetchreach", "curriculum", "fixed_0"),
          ("fig3_handreach", "cher", "her"))
LOOKS = 3
ALPHA = 0.05
Z_FIXED = 1.959963984540054


def committed_pairs(plan_name: str, x: str, y: str) -> np.ndarray:
    """(n, 2) AUCs of X and Y at the seeds both ran, from the plan's sources and looks' exports."""
    plan = PS.load_plan(ROOT / f"reports/plans/{plan_name}.yaml")
    state = D.read_state(plan, ROOT / "reports/data")
    runs = {a: R.arm_runs(plan, plan.arm(a), ROOT / "reports/data", len(state["looks"])) for a in (x, y)}
    seeds = sorted(set(runs[x]) & set(runs[y]))
    return np.array([[runs[x][s].auc, runs[y][s].auc] for s in seeds])


def _stat(pairs: np.ndarray, paired: bool) -> float:
    if paired:
        return P.signed_rank_test(pairs[:, 0] - pairs[:, 1])[0]
    return float(S.mann_whitney_z(pairs[:, 0], pairs[:, 1]))


def sequential(pool: np.ndarray, size: int, paired: bool, plans: int, rng, flip: bool = False
               ) -> tuple[float, float]:
    """(power or null error, E[seeds per arm]) of LOOKS looks of ``size`` pairs each."""
    t = [(k + 1) / LOOKS for k in range(LOOKS)]
    bounds = S.obf_boundaries(t, ALPHA)
    hits, seeds = 0, 0
    for _ in range(plans):
        draw = pool[rng.integers(0, len(pool), size * LOOKS)]
        if flip:
            swap = rng.integers(0, 2, len(draw)).astype(bool)
            draw[swap] = draw[swap][:, ::-1]
        for k in range(LOOKS):
            z = _stat(draw[: size * (k + 1)], paired)
            if abs(z) >= bounds[k]:
                hits += int(z > 0) if not flip else 1
                break
        seeds += size * (k + 1)
    return hits / plans, seeds / plans


def fixed(pool: np.ndarray, n: int, paired: bool, plans: int, rng) -> float:
    hits = 0
    for _ in range(plans):
        z = _stat(pool[rng.integers(0, len(pool), n)], paired)
        hits += int(z >= Z_FIXED)
    return hits / plans


def smallest(f, target: float, lo: int = 2, hi: int = 400) -> int:
    """The smallest integer n in [lo, hi] with f(n) ≥ target (f rises with n, up to its noise); hi if none."""
    if f(hi) < target:
        return hi
    while lo < hi:
        mid = (lo + hi) // 2
        if f(mid) >= target:
            hi = mid
        else:
            lo = mid + 1
    return lo


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    p.add_argument("--plans", type=int, default=2000)
    p.add_argument("--power", type=float, default=0.8)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    print(f"{LOOKS} equal looks, α = {ALPHA}, power {a.power:.0%}, {a.plans} simulated plans per point; AUC")
    print("| check (committed pairs) | n | Spearman | paired seq: look / E[seeds] / null | unpaired seq: look / "
          "E[seeds] / null | paired fixed n | unpaired fixed n | E[seeds] paired / unpaired |")
    print("|---|---|---|---|---|---|---|---|")
    from scipy.stats import spearmanr  # noqa: PLC0415
    for plan_name, x, y in CHECKS:
        pool = committed_pairs(plan_name, x, y)
        rho = float(spearmanr(pool[:, 0], pool[:, 1]).statistic)
        row = []
        for paired in (True, False):
            rng = np.random.default_rng(a.seed)
            size = smallest(lambda s: sequential(pool, s, paired, a.plans, np.random.default_rng(a.seed))[0], a.power,
                            hi=200)
            power, seeds = sequential(pool, size, paired, a.plans, rng)
            null, _ = sequential(pool, size, paired, a.plans, rng, flip=True)
            row.append((size, seeds, null, power))
        nfix = [smallest(lambda n: fixed(pool, n, paired, a.plans, np.random.default_rng(a.seed)), a.power, hi=600)
                for paired in (True, False)]
        (ps, pe, pn, _), (us, ue, un, _) = row
        print(f"| {plan_name}: {x} > {y} | {len(pool)} | {rho:.2f} | {ps} / {pe:.1f} / {pn:.3f} | {us} / {ue:.1f} / "
              f"{un:.3f} | {nfix[0]} | {nfix[1]} | {pe / ue:.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
