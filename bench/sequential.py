"""Power and expected seeds of the sequential design against a fixed design of the same power.

    .venv/bin/python bench/sequential.py [--plans 4000] [--seed 0]

At the observed FetchReach effect: CHER's and HER's per-seed AUCs of ``reports/data/fetchreach``
(20 seeds each), resampled with replacement, X from CHER's, Y from HER's. Side by side in one run:
  (a) the sequential design of ``reports/plans/fig2a_fetchreach.yaml``: CHER vs HER, looks of 20 seeds
      per arm up to 100, O'Brien–Fleming-type spending at α = 0.05, stopping when separated or when a
      large effect is ruled out (``analysis.sequential.simulate_family``); and without the futility stop;
  (b) fixed designs: one two-sided Mann–Whitney test (normal approximation, α = 0.05) at n seeds per
      arm, for n on a grid, and the n at which a fixed design has (a)'s power (interpolated).
Power counts separations in CHER's favour. The null's family-wise error of (a) is printed too.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from analysis import sequential as S  # noqa: E402
from analysis.load import load_sweeps  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
LOOKS = [20, 40, 60, 80, 100]


def observed_auc() -> tuple[np.ndarray, np.ndarray]:
    """Per-seed AUCs (mean of the test success curve) of CHER and HER in reports/data/fetchreach."""
    df = load_sweeps([ROOT / "reports/data/fetchreach"]).frame.sort_values("epoch")
    auc = df.groupby(["method", "trial_dir", "seed"])["test/success_rate"].mean()
    return auc.loc["cher"].to_numpy(), auc.loc["her"].to_numpy()


def fixed_power(cher: np.ndarray, her: np.ndarray, n: int, plans: int, rng: np.random.Generator) -> float:
    z = S.mann_whitney_z(rng.choice(cher, (plans, n)), rng.choice(her, (plans, n)))
    return float(np.mean(z >= 1.959963984540054))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0], allow_abbrev=False)
    p.add_argument("--plans", type=int, default=4000)
    p.add_argument("--seed", type=int, default=0)
    a = p.parse_args(argv)
    rng = np.random.default_rng(a.seed)
    cher, her = observed_auc()
    print(f"observed: {len(cher)} vs {len(her)} seeds, P(CHER > HER) = {S.prob_improvement_se(cher, her)[0]:.3f}, "
          f"median AUC {np.median(cher):.3f} vs {np.median(her):.3f}")
    rows = []
    for fut in (True, False):
        out = S.simulate_family(her, [LOOKS], [">"], 0.05, a.plans, rng, effect=cher, futility=fut)
        power = float(np.mean(out["rejected"][:, 0] & (out["z"][:, 0] > 0)))
        seeds = float(out["runs"][:, 0].mean())
        null = S.simulate_family(np.concatenate([cher, her]), [LOOKS], [">"], 0.05, a.plans, rng, futility=fut)
        rows.append((fut, power, seeds, float(null["rejected"].mean()), float(null["runs"].mean()),
                     np.bincount(out["look"][:, 0], minlength=6)[1:] / a.plans))
    grid = list(range(20, 141, 10))
    fixed = [fixed_power(cher, her, n, a.plans, rng) for n in grid]
    print("\nfixed design (one test at n seeds per arm): " + ", ".join(f"n={n}: {pw:.3f}" for n, pw in zip(grid, fixed)))
    print(f"\n{'design':<34} {'power':>6} {'E[seeds/arm]':>13} {'fixed n, same power':>20} {'null: FWER':>11} "
          f"{'E[seeds] null':>14}  stops by look")
    for fut, power, seeds, fwer, null_seeds, by_look in rows:
        # the fixed design's n at this power: linear interpolation on the simulated grid (monotone up to noise)
        mono = np.maximum.accumulate(fixed)
        n_same = float(np.interp(power, mono, grid)) if mono[0] <= power <= mono[-1] else float("nan")
        name = "sequential, 5 looks of 20" + (" + futility" if fut else "")
        print(f"{name:<34} {power:6.3f} {seeds:13.1f} {n_same:20.1f} {fwer:11.3f} {null_seeds:14.1f}  "
              + " ".join(f"{x:.2f}" for x in by_look))
    return 0


if __name__ == "__main__":
    sys.exit(main())
