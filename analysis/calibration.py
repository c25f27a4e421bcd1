"""python -m analysis.calibration SWEEP_DIR [...] — which budget learns: the score at each epoch as a budget.

A run's training does not depend on how many epochs follow, so epoch E of a longer run is the E-epoch
budget (only the test goals continue from one evaluation to the next). For each configuration and
each chosen epoch E this prints the budget (env steps, updates), the median and IQR over seeds of the
"final" test success at E (the mean over the last ``--final-epochs`` epochs up to E), the floor of
test goals met at reset where the runs report it, and the median core-minutes to reach E. The smallest
budget whose median lies in [--lo, --hi] (issue 10: [0.2, 0.8], far enough from 0 and 1 that learning
faster can show) is named in one line, or the line says that none does.

    python -m analysis.calibration reports/data/handreach_calibration --epochs 2,4,6,8,10
"""

from __future__ import annotations

import math
import sys
from typing import Sequence

import numpy as np
import pandas as pd

from cher_sweep import metrics as M

from .load import AnalysisError, core_s, load_sweeps
from .curves import ConfigCurve, config_curves
from cher_sweep.cli import ArgumentParser

CORE_S = "core_s"  # load.core_s, per row: the core seconds to reach that epoch

LO, HI = 0.2, 0.8


def _per_run_at(rows: pd.DataFrame, c: ConfigCurve, column: str, epoch: int) -> np.ndarray:
    """(runs,) ``column`` of each of ``c``'s runs at ``epoch`` (NaN where missing); ``rows`` is the frame
    indexed by (trial_dir, seed, epoch), one row each."""
    if column not in rows.columns:
        return np.full(len(c.run_ids), np.nan)
    return rows[column].reindex([(t, s, epoch) for t, s in c.run_ids]).to_numpy(float)


def budget_table(df: pd.DataFrame, epochs: Sequence[int] | None = None, final_epochs: int = 1,
                 lo: float = LO, hi: float = HI) -> pd.DataFrame:
    """One row per configuration × epoch E (default: every common epoch): the E-epoch budget's score."""
    by_run = df.drop_duplicates(["trial_dir", "seed", M.EPOCH]).assign(**{CORE_S: core_s}).set_index(
        ["trial_dir", "seed", M.EPOCH])
    rows = []
    for c in config_curves(df, M.TEST_SUCCESS, final_epochs=final_epochs):
        for e in (epochs if epochs is not None else c.epochs.tolist()):
            if e not in c.epochs:
                continue
            final = c.final_at(int(e))
            q25, med, q75 = np.percentile(final, [25, 50, 75])
            met = [_per_run_at(by_run, c, M.TEST_MET_AT_RESET, int(k)) for k in c.epochs[c.epochs <= e][-final_epochs:]]
            floor = float(np.nanmean(met)) if np.isfinite(met).any() else math.nan
            time_s = _per_run_at(by_run, c, CORE_S, int(e))
            rows.append({"sweep": c.sweep, "env": c.env, "label": c.label or c.method, "epoch": int(e),
                         "env_steps": int(np.nanmedian(_per_run_at(by_run, c, M.ENV_STEPS, int(e)))),
                         "grad_steps": int(np.nanmedian(_per_run_at(by_run, c, M.GRAD_STEPS, int(e)))),
                         "n_runs": len(final), "median": float(med), "q25": float(q25), "q75": float(q75),
                         "floor": floor, "core_min": float(np.nanmedian(time_s)) / 60.0,
                         "in_range": bool(lo <= med <= hi)})
    return pd.DataFrame(rows)


def _f(v: float, fmt: str = ".2f") -> str:
    return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else format(v, fmt)


def to_markdown(t: pd.DataFrame, final_epochs: int = 1) -> str:
    final = "last epoch" if final_epochs == 1 else f"mean of the last {final_epochs} epochs"
    head = (f"| sweep | env | config | epochs | env steps | updates | runs | median ({final}) | IQR | "
            f"floor (met at reset) | core-min |\n|---|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for r in t.itertuples():
        med = f"**{r.median:.2f}**" if r.in_range else f"{r.median:.2f}"
        lines.append(f"| {r.sweep} | {r.env} | {r.label} | {r.epoch} | {r.env_steps:,} | {r.grad_steps:,} | "
                     f"{r.n_runs} | {med} | {r.q25:.2f}–{r.q75:.2f} | {_f(r.floor)} | {_f(r.core_min, '.1f')} |")
    return "\n".join(lines)


def verdicts(t: pd.DataFrame, lo: float = LO, hi: float = HI) -> list[str]:
    """Per (sweep, env, config): the smallest budget whose median lies in [lo, hi], or that none does."""
    out = []
    for (sw, env, lab), g in t.groupby(["sweep", "env", "label"], sort=False):
        hit = g[g["in_range"]]
        best = g.loc[g["median"].idxmax()]
        above = (f"; {best['median'] - best['floor']:+.2f} against its floor {best['floor']:.2f}"
                 if not math.isnan(best["floor"]) else "")
        if len(hit):
            r = hit.iloc[0]
            out.append(f"{sw}: {env}: {lab}: the smallest budget here with a median in [{lo:g}, {hi:g}] is "
                       f"{r['epoch']} epoch(s) (median {r['median']:.2f}, {r['core_min']:.1f} core-min)")
        else:
            out.append(f"{sw}: {env}: {lab}: no budget here has a median in [{lo:g}, {hi:g}]; the highest is "
                       f"{best['median']:.2f} at {best['epoch']} epoch(s){above}")
    return out


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m analysis.calibration", description=__doc__.splitlines()[0])
    p.add_argument("sweeps", nargs="+", help="sweep folders (or a folder of them)")
    p.add_argument("--epochs", help="comma list of epochs to tabulate (default: every epoch)")
    p.add_argument("--final-epochs", type=int, default=1, help="'final' = the mean over this many epochs up to E")
    p.add_argument("--lo", type=float, default=LO)
    p.add_argument("--hi", type=float, default=HI)
    a = p.parse_args(argv)
    try:
        epochs = [int(x) for x in a.epochs.split(",")] if a.epochs else None
    except ValueError:
        print(f"error: --epochs {a.epochs!r}: allowed: a comma list of whole numbers, e.g. 2,4,6", file=sys.stderr)
        return 2
    if a.final_epochs < 1:
        print(f"error: --final-epochs {a.final_epochs}: allowed: a count ≥ 1", file=sys.stderr)
        return 2
    try:
        df = load_sweeps(a.sweeps).frame
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    t = budget_table(df, epochs, a.final_epochs, a.lo, a.hi)
    print(to_markdown(t, a.final_epochs))
    print()
    for line in verdicts(t, a.lo, a.hi):
        print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
