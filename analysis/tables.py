"""The paper's comparison tables from the configurations (``analysis.curves``): per env × configuration,
over seeds, and the decisions between them. ``analysis.render`` writes them as Markdown, LaTeX and CSV.

Columns of a summary (one row per configuration = env × method × whatever else varies):

* ``final_median`` [``final_q25``, ``final_q75``]: the metric at the final epoch, median and IQR over seeds;
* ``best_median`` / ``best_epoch``: the highest point of the median curve and where it is;
* ``auc_of_median`` ("AUC of median"): the area under the median curve divided by the number of epochs
  (``stats.auc``), in [0, 1] for success rates. Not a run's AUC (the mean of its own curve), which the
  decisions and claims compare and whose mean over seeds is ``run_auc_mean`` ("mean AUC");
* ``epochs_to_0.5`` / ``epochs_to_0.9``: the first epoch where the median curve reaches it (— if never);
* ``n_seeds``, and ``note`` for fewer than 5 seeds or unfinished runs.

"Final epoch" is the last epoch that every seed of the configuration has reached: for a finished
sweep the planned last epoch, for a running one the epoch the slowest seed is at (noted). The
best configuration per env (highest final median; ties all marked) is marked ``best``, bold when rendered.
"""

from __future__ import annotations

import math
import zlib
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd

from cher_sweep import metrics as M
from cher_sweep.config import CherConfig

from . import stats
from .curves import DASH, ConfigCurve, fmt_value, varying_factors
from .render import comparison_sentence, family_sentence, seeds_words

MIN_SEEDS = 5
THRESHOLDS = (0.5, 0.9)


def summarize(curves: Sequence[ConfigCurve], rng: np.random.Generator | None = None, reps: int = 2000) -> pd.DataFrame:
    """One row per configuration with the paper's numbers (see the module docstring), and per-run
    statistics over seeds with bootstrap CIs from ``rng`` (default: a generator seeded 0)."""
    rng = rng if rng is not None else np.random.default_rng(0)
    rows = []
    factors = varying_factors(curves)
    for c in curves:
        has = c.runs.shape[1] > 0
        fin = c.final
        fm, f25, f75 = (stats.median_iqr(fin[:, None]) if has else ([np.nan],) * 3)
        row = {"sweep": c.sweep, "env": c.env, "method": c.method, "label": c.label}
        for f in factors:
            row[f] = c.factors.get(f, np.nan if f in ("lambda0", "eta", "fixed_lambda") else "")
        best_i = int(np.nanargmax(c.median)) if has and not np.isnan(c.median).all() else None
        row.update({
            "n_seeds": len(c.runs),
            "final_epoch": int(c.epochs[-1]) if has else 0,
            "epochs_planned": c.epochs_planned,
            "final_median": float(fm[0]), "final_q25": float(f25[0]), "final_q75": float(f75[0]),
            "best_median": float(c.median[best_i]) if best_i is not None else np.nan,
            "best_epoch": int(c.epochs[best_i]) if best_i is not None else None,
            "auc_of_median": stats.auc(c.median) if has else np.nan,
        })
        for t in THRESHOLDS:
            row[f"epochs_to_{t:g}"] = stats.epochs_to_reach(c.median, t, c.epochs) if has else None
        row["n_unfinished"] = c.n_unfinished
        # Per run, then over seeds with a bootstrap CI: AUC (mean), epochs to 0.9 (median; inf = never).
        row["final_epochs"] = c.final_epochs
        if has:
            row["run_auc_mean"], row["run_auc_lo"], row["run_auc_hi"] = stats.bootstrap_ci(
                c.auc_runs, lambda a: np.mean(a, axis=1), rng, reps)
            e9 = stats.run_epochs_to_reach(c.runs, 0.9, c.epochs)
            row["run_epochs_to_0.9_median"], row["run_epochs_to_0.9_lo"], row["run_epochs_to_0.9_hi"] = (
                stats.bootstrap_ci(e9, lambda a: np.median(a, axis=1), rng, reps))
            row["n_reached_0.9"] = int(np.isfinite(e9).sum())
        else:
            for k in ("run_auc_mean", "run_auc_lo", "run_auc_hi", "run_epochs_to_0.9_median", "run_epochs_to_0.9_lo",
                      "run_epochs_to_0.9_hi"):
                row[k] = np.nan
            row["n_reached_0.9"] = 0
        row["note"] = _note(c)
        rows.append(row)
    df = pd.DataFrame(rows)
    if len(df):
        # Best to the shown precision: configurations that print the same top value are all marked.
        shown = df["final_median"].round(2)
        df["best"] = (shown == shown.groupby([df["sweep"], df["env"]]).transform("max")) & shown.notna()
        # Nothing learned anywhere in an env: no ranking, no bold "best" (``nothing_learned``).
        flat = {(sw, env) for sw, env, _ in nothing_learned(curves)}
        df["comparable"] = [(sw, env) not in flat for sw, env in zip(df["sweep"], df["env"])]
        df["best"] &= df["comparable"]
        for t in THRESHOLDS:
            df[f"epochs_to_{t:g}"] = df[f"epochs_to_{t:g}"].astype("Int64")
        df["best_epoch"] = df["best_epoch"].astype("Int64")
    return df


def _note(c: ConfigCurve) -> str:
    notes = []
    if len(c.runs) < MIN_SEEDS:
        notes.append(f"n<{MIN_SEEDS}")
    if c.n_unfinished:
        at = int(c.epochs[-1]) if c.runs.shape[1] else 0
        notes.append(f"{c.n_unfinished}/{len(c.runs)} unfinished (epoch {at}/{c.epochs_planned})")
    return "; ".join(notes)


def seed_warnings(curves: Sequence[ConfigCurve]) -> list[str]:
    """One line per sweep naming configurations with fewer than MIN_SEEDS seeds."""
    by: dict[str, list[str]] = {}
    for c in curves:
        if len(c.runs) < MIN_SEEDS:
            by.setdefault(c.sweep, []).append(f"{c.label} on {c.env}: {len(c.runs)}")
    out = [f"{sw}: {len(v)} configurations have fewer than {MIN_SEEDS} seeds, so medians and IQRs are rough "
           f"({'; '.join(v[:4])}{' …' if len(v) > 4 else ''})" for sw, v in by.items()]
    rep: dict[str, list[str]] = {}
    for c in curves:
        if c.n_repeated_seeds:
            rep.setdefault(c.sweep, []).append(f"{c.label} on {c.env}: {c.n_repeated_seeds}")
    out += [f"{sw}: runs repeating a seed of the same configuration were counted once ({'; '.join(v[:4])}"
            f"{' …' if len(v) > 4 else ''})" for sw, v in rep.items()]
    for c in curves:
        for tdir, seed, last in c.dropped:
            out.append(f"{c.sweep}: dropped seed {seed} of {c.label} on {c.env} ({Path(tdir).name}): its trial failed "
                       f"for good at epoch {last} of {c.epochs_planned}; the other {len(c.runs)} seeds keep their "
                       f"final epoch {int(c.epochs[-1]) if c.runs.shape[1] else 0}")
    return out


def failed_runs(df: pd.DataFrame, errored_trials: Iterable[str]) -> list[tuple[str, int]]:
    """Runs (trial_dir, seed) of a finished sweep that stopped for good: unfinished, in a trial with an
    error (Tune's error.txt: a crash, or a TrainingError on non-finite values, i.e. a diverged run).

    A sweep counts as finished when every unfinished run is such a run; while any other run is still
    short of its planned epochs (the sweep runs, or Tune may retry), nothing is dropped.
    """
    if not len(df):
        return []
    names = {Path(str(t)).name for t in errored_trials}
    g = df.groupby(["trial_dir", "seed"], sort=False)
    prog = g.agg(last=(M.EPOCH, "max"), planned=("epochs_planned", "max")).reset_index()
    unfinished = prog[prog["last"] < pd.to_numeric(prog["planned"], errors="coerce").fillna(0)]
    failed = unfinished["trial_dir"].map(lambda t: Path(str(t)).name in names)
    if not len(unfinished) or not failed.all():
        return []
    return [(str(t), int(sd)) for t, sd in zip(unfinished["trial_dir"], unfinished["seed"])]


# A success rate that never gets this far above its floor (the share of test goals met at reset, 0 where
# unknown) in any configuration of an env: the budget learned nothing there.
NOTHING_LEARNED_BELOW = 0.05


def nothing_learned(curves: Sequence[ConfigCurve], below: float = NOTHING_LEARNED_BELOW) -> list[tuple[str, str, str]]:
    """(sweep, env, one line) for every env where every configuration's median curve stays below ``below``
    above the floor at every epoch: this budget cannot compare them, so nothing there is ranked or bolded.

    The floor is the share of test goals met at reset (``ConfigCurve.floor``): on HandReach about 0.1,
    which a policy that holds the hand still scores without having learned to reach.
    """
    out = []
    by: dict[tuple[str, str], list[ConfigCurve]] = {}
    for c in curves:
        by.setdefault((c.sweep, c.env), []).append(c)
    for (sw, env), cs in by.items():
        if not cs[0].metric.endswith(("success_rate", "success_auc")):
            continue  # a rate in [0, 1] only: 0.05 means nothing for Q values or losses
        peaks = [float(np.nanmax(c.median)) for c in cs if c.runs.shape[1] and not np.isnan(c.median).all()]
        floor = env_floor(cs, env)
        known = not math.isnan(floor)
        if peaks and max(peaks) < (floor if known else 0.0) + below:
            where = (f"within {below:g} of the {floor:.2f} that test goals met at reset give" if known
                     else f"below {below:g}")
            out.append((sw, env, f"{sw}: {env}: every configuration ({len(cs)}) stays {where} (highest median "
                                 f"{max(peaks):.2f}): this budget cannot compare them; nothing is ranked"))
    return out


# Floors from this share up are worth a line and a line in the figures (HandReach: 0.10; Fetch: 0).
FLOOR_SHOWN = 0.01


def env_floor(curves: Sequence[ConfigCurve], env: str) -> float:
    """The highest known floor (``ConfigCurve.floor``) among ``env``'s configurations; NaN if none is known."""
    floors = [c.floor for c in curves if c.env == env and not math.isnan(c.floor)]
    return max(floors) if floors else math.nan


def floor_lines(curves: Sequence[ConfigCurve]) -> list[str]:
    """One line per (sweep, env) whose floor is at least FLOOR_SHOWN, so a reader does not take it for learning."""
    out = []
    for sw, env in dict.fromkeys((c.sweep, c.env) for c in curves):
        f = env_floor([c for c in curves if c.sweep == sw], env)
        if f >= FLOOR_SHOWN:
            out.append(f"{sw}: {env}: {f:.2f} of the test goals are met at reset (test/met_at_reset), so a policy "
                       f"that holds still scores about {f:.2f}; read success against that floor")
    return out


def env_lines(curves: Sequence[ConfigCurve]) -> list[str]:
    """What a reader must know before the tables: each env's floor (``floor_lines``), then each env where
    nothing learned (``nothing_learned``)."""
    return floor_lines(curves) + [line for _sw, _env, line in nothing_learned(curves)]


# --------------------------------------------------------------------------------------
# statistics tables


def iqm_table(curves: Sequence[ConfigCurve], rng: np.random.Generator, reps: int = 2000) -> pd.DataFrame:
    """IQM of the final scores per configuration with a bootstrap CI over seeds, and per label over all envs
    (rliable's aggregate: the IQM of all runs × envs, runs resampled within each env)."""
    rows = []
    for c in curves:
        if c.runs.shape[1]:
            p, lo, hi = stats.iqm_ci([c.final], rng, reps)
            rows.append({"sweep": c.sweep, "env": c.env, "label": c.label, "n_runs": len(c.runs),
                         "iqm": p, "lo": lo, "hi": hi})
    by: dict[tuple, list[ConfigCurve]] = {}
    for c in curves:
        if c.runs.shape[1]:
            by.setdefault((c.sweep, c.label), []).append(c)
    n_envs = {sw: len({c.env for c in curves if c.sweep == sw}) for sw in {c.sweep for c in curves}}
    for (sw, label), cs in by.items():
        if len(cs) > 1 and n_envs[sw] > 1:
            p, lo, hi = stats.iqm_ci([c.final for c in cs], rng, reps)
            rows.append({"sweep": sw, "env": f"all ({len(cs)} envs)", "label": label,
                         "n_runs": sum(len(c.runs) for c in cs), "iqm": p, "lo": lo, "hi": hi})
    return pd.DataFrame(rows, columns=["sweep", "env", "label", "n_runs", "iqm", "lo", "hi"])


COMPARISON_COLUMNS = ("sweep", "env", "epoch", "x", "y", "n_x", "n_y", "p_improve", "lo", "hi", "mann_whitney_p",
                      "separated", "statement")


def comparisons(curves: Sequence[ConfigCurve], rng: np.random.Generator, x_method: str = "cher",
                y_method: str = "her", reps: int = 2000) -> tuple[pd.DataFrame, list[stats.PairTest]]:
    """P(X improves on Y) on final scores, per env and aggregated over envs, for every X configuration
    against the (single) Y configuration of the same sweep and env."""
    rows, comps = [], []
    pairs: dict[tuple, list[tuple[ConfigCurve, ConfigCurve]]] = {}
    for sw in dict.fromkeys(c.sweep for c in curves):
        for env in dict.fromkeys(c.env for c in curves if c.sweep == sw):
            here = [c for c in curves if c.sweep == sw and c.env == env and c.runs.shape[1]]
            ys = [c for c in here if c.method == y_method]
            if len(ys) != 1:
                continue
            for x in (c for c in here if c.method == x_method):
                pairs.setdefault((sw, x.label, ys[0].label), []).append((x, ys[0]))
    for (sw, xl, yl), ps in pairs.items():
        finals = []
        for x, y in ps:
            # Both at the same epoch: the last one every seed of both reached (a running sweep may differ).
            ep = int(min(x.epochs[-1], y.epochs[-1]))
            fx, fy = x.final_at(ep), y.final_at(ep)
            finals.append((fx, fy))
            where = x.env if ep == max(x.epochs_planned, y.epochs_planned) else f"{x.env} at epoch {ep}"
            cmp = stats.compare(xl, yl, [fx], [fy], rng, reps=reps)
            comps.append(cmp)
            rows.append(_cmp_row(sw, x.env, cmp, ep, comparison_sentence(cmp, where)))
        if len(ps) > 1:
            cmp = stats.compare(xl, yl, [f for f, _ in finals], [f for _, f in finals], rng, reps=reps)
            comps.append(cmp)
            rows.append(_cmp_row(sw, f"all ({len(ps)} envs)", cmp, None, comparison_sentence(cmp, f"all {len(ps)} envs")))
    return pd.DataFrame(rows, columns=COMPARISON_COLUMNS), comps


def _at_cher_default(c: ConfigCurve) -> bool:
    """Is this CHER configuration the authors' default (``cher_sweep.config.CherConfig()``) in every factor
    that varies? Not applicable (—) counts as default; η is left out: under the per-epoch form it follows
    from λ's growth and the budget, so it is the default wherever the growth is."""

    default = CherConfig()
    for f, v in c.factors.items():
        attr = {"cher_variant": "variant"}.get(f, f.removeprefix("cher."))
        if f == "eta" or fmt_value(v) == DASH:
            continue
        if not hasattr(default, attr):
            return False
        want = getattr(default, attr)
        if isinstance(want, bool) or not isinstance(want, (int, float)):
            if str(v) != str(want):
                return False
            continue
        try:  # display strings ("1.2274") against the full default (1.22735…)
            if not math.isclose(float(v), float(want), rel_tol=1e-3):
                return False
        except (TypeError, ValueError):
            return False
    return True


def references(cs: Sequence[ConfigCurve]) -> tuple[list[ConfigCurve], list[ConfigCurve]]:
    """Split one env's configurations into (references, the rest): the pairs every sweep table and every
    claim tests are each of the rest against each reference, and the references against each other.

    References: HER (once per env and seed) when it has one configuration and there are others; and where
    CHER has several configurations (an ablation), the one at the authors' defaults (``_at_cher_default``:
    the authors' variant of B5, the default λ0 of Fig. 4, the curriculum of Fig. 5, the default growth of
    the η sweep). Neither found: every configuration is a reference (all pairs).
    """
    by: dict[str, list[ConfigCurve]] = {}
    for c in cs:
        by.setdefault(c.method, []).append(c)
    refs = []
    if len(by.get("cher", [])) > 1:
        default = [c for c in by["cher"] if _at_cher_default(c)]
        refs += default[:1] if len(default) == 1 else []
    if len(by.get("her", [])) == 1 and len(cs) > 1:
        refs += by["her"]
    if not refs:
        return list(cs), []
    return refs, [c for c in cs if all(c is not r for r in refs)]


def pair_rng(seed: int, *names: str) -> np.random.Generator:
    """A generator for one pair, derived from ``seed`` and the pair's names (sweep, env, measure, X, Y): the
    pair gets the same draws whichever table or claim computes it, and in whatever order."""
    return np.random.default_rng([int(seed), zlib.crc32("\x1f".join(names).encode())])


def core_hours_for(x: ConfigCurve, y: ConfigCurve, n: float) -> float:
    """Core-hours of training that n seeds per arm would add to what x and y have, at their runs' mean
    ``time_s``."""
    if not math.isfinite(n):
        return math.inf
    tx, ty = (float(np.nanmean(c.run_time_s)) if np.isfinite(c.run_time_s).any() else math.nan for c in (x, y))
    return M.core_hours(max(0.0, n - len(x.runs)) * tx + max(0.0, n - len(y.runs)) * ty)


def pairwise(curves: Sequence[ConfigCurve], seed: int = 0, reps: int = stats.BOOT_RESAMPLES,
             alpha: float = 0.05, power: float = 0.8) -> tuple[pd.DataFrame, list[str]]:
    """Decide every pair against its references, per sweep and env, on "final" and on per-run AUC.

    Pairs (``references``): each configuration against each reference, and the references against each
    other. One family per (sweep, env, measure), Holm-adjusted (``stats.decide``); at the last epoch both
    configurations' seeds reached; each pair's draws from ``pair_rng(seed, …)``. A pair these seeds
    cannot separate gets the seeds per arm that would separate it with probability ``power`` at its
    observed P(X > Y) and its Holm level (``stats.noether_seeds``), and what they would cost.
    Envs where nothing learned (``nothing_learned``) get their one line instead of tests.
    Returns the table (one row per test) and the plain statements, flat-env lines first.
    """
    flat = {(sw, env): line for sw, env, line in nothing_learned(curves)}
    rows, lines = [], [line for line in flat.values()]
    for sw in dict.fromkeys(c.sweep for c in curves):
        for env in dict.fromkeys(c.env for c in curves if c.sweep == sw):
            if (sw, env) in flat:
                continue
            cs = [c for c in curves if c.sweep == sw and c.env == env and c.runs.shape[1]]
            refs, vals = references(cs)
            pairs = [(v, r) for v in vals for r in refs]
            pairs += [(a, b) for i, a in enumerate(refs) for b in refs[i + 1:]]
            if not pairs:
                continue
            for measure in ("final", "auc"):
                data = []
                for x, y in pairs:
                    ep = int(min(x.epochs[-1], y.epochs[-1]))
                    data.append((x, y, ep, x.measure_at(measure, ep), y.measure_at(measure, ep)))
                k = cs[0].final_epochs
                what = ("final" if k == 1 else f"final (mean of the last {k} epochs)") if measure == "final" else "AUC"
                tests = stats.decide([(x.label, y.label, fx, fy) for x, y, _, fx, fy in data],
                                     [pair_rng(seed, sw, env, measure, x.label, y.label) for x, y, *_ in data],
                                     reps=reps, alpha=alpha)
                for (x, y, ep, _, _), t in zip(data, tests):
                    n = math.nan if t.separated else stats.noether_seeds(t.p_improve, t.holm_level, power)
                    hours = math.nan if t.separated else core_hours_for(x, y, n)
                    said = family_sentence(t, f"{env}, {what}")
                    st = said if t.separated else f"{said[:-1]}; {seeds_words(n, hours)}."
                    rows.append({"sweep": sw, "env": env, "measure": measure, "epoch": ep, "x": t.x_name,
                                 "y": t.y_name, "reference": y in refs and x in vals, "n_x": t.n_x, "n_y": t.n_y,
                                 "p_improve": t.p_improve, "lo": t.lo, "hi": t.hi, "lo_mcse": t.lo_mcse,
                                 "hi_mcse": t.hi_mcse, "mann_whitney_p": t.p_value, "p_method": t.p_method,
                                 "p_holm": t.p_holm, "p_holm_mcse": t.p_holm_mcse, "holm_level": t.holm_level,
                                 "family_size": len(tests), "separated": t.separated, "seeds_needed": n,
                                 "core_hours_needed": hours, "statement": st})
                    lines.append(st)
    cols = ["sweep", "env", "measure", "epoch", "x", "y", "reference", "n_x", "n_y", "p_improve", "lo", "hi",
            "lo_mcse", "hi_mcse", "mann_whitney_p", "p_method", "p_holm", "p_holm_mcse", "holm_level", "family_size",
            "separated", "seeds_needed", "core_hours_needed", "statement"]
    return pd.DataFrame(rows, columns=cols), lines


def _cmp_row(sw: str, env: str, c: stats.PairTest, epoch: int | None, statement: str) -> dict[str, Any]:
    return {"sweep": sw, "env": env, "epoch": epoch, "x": c.x_name, "y": c.y_name, "n_x": c.n_x, "n_y": c.n_y,
            "p_improve": c.p_improve, "lo": c.lo, "hi": c.hi, "mann_whitney_p": c.p_value,
            "separated": c.separated, "statement": statement}
