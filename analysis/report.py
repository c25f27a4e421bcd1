"""Tie load → tables/stats → plots together per sweep, and write the one-file Markdown report.

Output layout under ``--out DIR`` (default ``reports``): one folder per sweep, ``DIR/<sweep>/``, or
``DIR`` itself when its name is the sweep's (``make ablation`` writes ``reports/lambda0/``):

    main.{md,csv,tex}        per env × configuration (the paper's layout)
    ablation.{md,csv,tex}    the same with one column per varying CHER setting (when one varies)
    stats.md, iqm.csv        IQM + bootstrap CIs, every decision (pairwise.csv: each configuration against
                             its references, Holm per env × measure, the same numbers as the claims)
    comparisons.csv          P(CHER > HER) aggregated over a sweep's envs (rliable-style; per env: pairwise.csv)
    curves.{png,pdf}         Fig. 2a / 3;  ablation.{png,pdf}: Fig. 4 / 5;  selection_<env>.{png,pdf}: Fig. 2b/c
    DIR/report.md            everything above for all sweeps given, with scale, workers and versions
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from cher_sweep import metrics as M

from . import plots, render, stats, tables
from .curves import CURRICULUM, FACTOR_NAMES, ConfigCurve, config_curves, fmt_value, varying_factors
from .load import AnalysisError, Results, Sweep, iter_snapshot_runs, load_snapshot


@dataclass
class SweepAnalysis:
    sweep: Sweep
    frame: pd.DataFrame
    curves: list[ConfigCurve]
    summary: pd.DataFrame
    factors: list[str]  # CHER settings that vary (ablation columns)
    iqm: pd.DataFrame
    comparisons: pd.DataFrame
    statements: list[str]
    warnings: list[str]
    files: dict[str, list[Path]] = field(default_factory=dict)
    pairwise: pd.DataFrame = field(default_factory=pd.DataFrame)  # every pair that matters, Holm per family
    decisions: list[str] = field(default_factory=list)  # plain sentences: flat envs, then each test
    final_epochs: int = 1

    @property
    def name(self) -> str:
        return self.sweep.name


def sweep_curves(results: Results, sweep: Sweep, metric: str = M.TEST_SUCCESS,
                 final_epochs: int = 1) -> list[ConfigCurve]:
    """One sweep's configurations, its permanently failed runs left out: what its tables and its claims
    both decide on."""
    d = results.frame[results.frame["sweep"] == sweep.name]
    return config_curves(d, metric, results.config_columns, final_epochs=final_epochs,
                         drop_runs=tables.failed_runs(d, sweep.errored_trials))


def analyse(results: Results, metric: str = M.TEST_SUCCESS, rng: np.random.Generator | None = None,
            reps: int = 2000, final_epochs: int = 1, seed: int = 0,
            pair_reps: int = stats.BOOT_RESAMPLES) -> list[SweepAnalysis]:
    """final_epochs: "final" is the mean over each run's last that many epochs (1: the last epoch, the
    paper's reading; more where one epoch's test estimate is noisy). The pairwise decisions draw from
    ``seed`` per pair (``tables.pair_rng``), ``pair_reps`` resamples each, as the claims do."""
    if final_epochs < 1:
        raise AnalysisError(f"--final-epochs: got {final_epochs}; allowed: an integer ≥ 1")
    rng = rng if rng is not None else np.random.default_rng(0)
    df = results.frame
    if metric not in df.columns or df[metric].isna().all():
        have = [c for c in df.columns if "/" in c or c in (M.ENV_STEPS, M.TIME_S)]
        raise AnalysisError(f"--metric: {metric!r} is not in the results; have: {', '.join(have)}")
    out = []
    for s in results.sweeps:
        d = df[df["sweep"] == s.name]
        if not len(d) or d[metric].isna().all():
            out.append(SweepAnalysis(s, d, [], pd.DataFrame(), [], pd.DataFrame(), pd.DataFrame(), [],
                                     list(s.warnings)))
            continue
        curves = sweep_curves(results, s, metric, final_epochs)
        # a child stream: the per-run CIs leave the IQM and comparison bootstraps' draws as they were
        summary = tables.summarize(curves, rng.spawn(1)[0], reps)
        factors = varying_factors(c for c in curves if c.method == "cher")
        iqm = tables.iqm_table(curves, rng, reps)
        if s.decided_by:  # a pool of a plan's looks: the plan decides its pairs, once (analysis.pool)
            pw, decisions, comps, cl = pd.DataFrame(), [], pd.DataFrame(columns=tables.COMPARISON_COLUMNS), []
        else:
            comps, cl = tables.comparisons(curves, rng, reps=reps)
            # Per env, CHER against HER is pairwise's (Holm-adjusted) decision; only the aggregate over envs,
            # which pairwise does not make, stays here, so no pair gets a second, unadjusted verdict.
            agg = comps["epoch"].isna().to_numpy() if len(comps) else np.zeros(0, bool)
            comps, cl = comps[agg].reset_index(drop=True), [c for c, keep in zip(cl, agg) if keep]
            pw, decisions = tables.pairwise(curves, seed, reps=pair_reps)
        out.append(SweepAnalysis(s, d, curves, summary, factors, iqm, comps, list(comps["statement"]),
                                 list(s.warnings) + tables.seed_warnings(curves), pairwise=pw, decisions=decisions,
                                 final_epochs=final_epochs))
    return out


def _ablation_rows(a: SweepAnalysis) -> pd.DataFrame:
    """The ablation table: CHER's values and its references (HER; the curriculum CHER of Fig. 5)."""
    return a.summary[(a.summary["method"] == "cher") | (a.summary["method"] == "her")]


def stats_text(a: SweepAnalysis) -> str:
    """stats.md: IQM and CHER-vs-HER (as before), per-run AUC and epochs to 0.9, then every pairwise decision."""
    parts = [render.stats_markdown(a.iqm, a.comparisons)]
    runs = render.runs_markdown(a.summary)
    if runs:
        parts.append("Per run, over seeds (95 % bootstrap CIs): AUC = the mean of a run's test curve (mean AUC: its mean "
                     "over seeds; not the tables' AUC of median); epochs to 0.9 = its first epoch at ≥ 0.9 (never = not "
                     "within the budget).\n\n" + runs)
    if a.sweep.decided_by:
        parts.append("No pairwise decisions here: these runs include the looks of "
                     + ", ".join(f"plan `{p}`" for p in a.sweep.decided_by)
                     + ", which decides them with its seeds in looks (`reports/<plan>/decision.md`). Fixed-sample "
                     "tests of seeds added look by look would overstate them.\n")
    elif len(a.pairwise) or a.decisions:
        k = a.final_epochs
        parts.append(f"Decisions, on final ({'the last epoch' if k == 1 else f'the mean of the last {k} epochs'}) and "
                     "on per-run AUC, each configuration against its references (HER; in an ablation also CHER at "
                     "the authors' defaults), the same tests the claims read: P(X > Y) + ½P(X = Y) with a BCa "
                     f"bootstrap CI ({stats.BOOT_RESAMPLES} resamples), two-sided Mann–Whitney (exact; a permutation "
                     "test when there are ties), Holm-adjusted within each env × measure. Where the seeds cannot "
                     "separate a pair: the seeds per arm that would with 80 % power at its observed P(X > Y) and "
                     "its Holm level (Noether), and their core-hours at its runs' mean time.\n\n"
                     + render.pairwise_markdown(a.pairwise, a.decisions))
    return "\n".join(p for p in parts if p)


def sweep_dir(out: Path, name: str) -> Path:
    return out if out.name == name else out / name


def write_tables(a: SweepAnalysis, out: Path, formats: Sequence[str]) -> None:
    if not a.curves:
        return
    d = sweep_dir(out, a.name)
    a.files["main"] = render.write_table(a.summary, d / "main", formats,
                                         caption=f"{a.name}: {_metric_caption(a)}")
    if a.factors:
        abl = _ablation_rows(a)
        a.files["ablation"] = render.write_table(abl, d / "ablation", formats, factors=a.factors, ablation=True,
                                                 caption=f"{a.name}: ablation over "
                                                         f"{', '.join(FACTOR_NAMES.get(f, f) for f in a.factors)}")
    d.mkdir(parents=True, exist_ok=True)
    (d / "stats.md").write_text(stats_text(a))
    a.iqm.to_csv(d / "iqm.csv", index=False)
    a.comparisons.to_csv(d / "comparisons.csv", index=False)
    a.pairwise.to_csv(d / "pairwise.csv", index=False)
    a.files["stats"] = [d / "stats.md", d / "iqm.csv", d / "comparisons.csv", d / "pairwise.csv"]


def _metric_caption(a: SweepAnalysis) -> str:
    k = a.final_epochs
    fin = "final-epoch" if k == 1 else f"final (mean of each run's last {k} epochs)"
    return (f"{fin} median over seeds (IQR = 25th–75th percentile); AUC of median = mean of the median curve "
            "(not a run's AUC, the mean of its own curve, which the decisions compare)")


def write_figures(a: SweepAnalysis, out: Path, metric: str = M.TEST_SUCCESS) -> None:
    if not a.curves:
        return
    d = sweep_dir(out, a.name)
    scale = a.sweep.meta.get("scale", "")
    a.files["curves"] = plots.plot_curves(a.curves, d / "curves", metric,
                                          title=f"{a.name}{f' ({scale} scale)' if scale else ''}: median and IQR over seeds")
    if a.factors:
        a.files["ablation_fig"] = plots.plot_ablation(
            a.curves, d / "ablation", metric,
            title=f"{a.name}: CHER by {_factor_words(a.factors)} ({_default_words(a)}references black: HER dashed"
                  f"{', CHER (curriculum) dotted' if _has_curriculum_ref(a) else ''})")
    # Selection scatter: the first CHER run per env that saved snapshots, its first and last epoch.
    done: set[str] = set()
    cher = a.frame[a.frame["method"] == "cher"]
    for row, files in iter_snapshot_runs(cher):
        if row["env"] in done:
            continue
        done.add(row["env"])
        eps = sorted(files)
        picks = [eps[0], eps[-1]] if len(eps) > 1 else eps[:1]
        snaps = [load_snapshot(files[e]) for e in picks]
        env_tag = str(row["env"]).split("-")[0]
        a.files.setdefault("selection", []).extend(plots.plot_selection(
            snaps, d / f"selection_{env_tag}", title=f"{row['env']}: CHER selection, seed {row['seed']} "
                                                     f"({'early vs late' if len(picks) > 1 else 'one snapshot'})"))


def _factor_words(factors: Sequence[str]) -> str:
    if len(factors) > 3:  # cher_variants: one switch at a time; the legend names each
        return "configuration"
    return ", ".join(FACTOR_NAMES.get(f, f) for f in factors)


def _default_words(a: SweepAnalysis) -> str:
    """"CHER: λ0=1; ": what the default CHER's line stands for, where its legend names no value."""
    for c in a.curves:
        if c.method == "cher" and c.label in ("CHER", f"CHER {CURRICULUM}") and c.factors:
            fs = [f for f in a.factors if f in c.factors and f != "fixed_lambda"][:1 if len(a.factors) > 3 else None]
            vals = ", ".join(f"{FACTOR_NAMES.get(f, f.split('.')[-1])}={fmt_value(c.key[f])}" for f in fs)
            return f"{c.label}: {vals}; " if vals else ""
    return ""


def _has_curriculum_ref(a: SweepAnalysis) -> bool:
    cher = [c for c in a.curves if c.method == "cher"]
    return any(c.key.get("lambda_schedule") == "fixed" for c in cher) and any(
        c.key.get("lambda_schedule") not in ("fixed", "") for c in cher)


def print_tables(a: SweepAnalysis, file=None) -> None:
    if not a.curves:
        return
    print(f"## {a.name}\n", file=file)
    for line in tables.env_lines(a.curves):
        print(line + "\n", file=file)
    print(render.to_markdown(a.summary), file=file)
    if a.factors:
        print(render.to_markdown(_ablation_rows(a), a.factors, ablation=True), file=file)
    st = stats_text(a)
    if st:
        print(st, file=file)


def _rel(p: Path, start: Path) -> str:
    return os.path.relpath(p, start).replace(os.sep, "/")


def write_report(analyses: Sequence[SweepAnalysis], out: Path, metric: str = M.TEST_SUCCESS) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "report.md"
    L = ["# Sweep report", "", f"Metric: `{metric}`. Tables: median over seeds at the final epoch every seed "
         "reached, IQR = 25th–75th percentile, AUC of median = area under the median curve / number of epochs, epochs to "
         "0.5 / 0.9 of the median curve (— never). Best per env in bold. Statistics on final-epoch scores: IQM "
         "with a stratified bootstrap 95 % CI; P(X > Y) = P(X > Y) + ½ P(X = Y) over seed pairs with a bootstrap "
         "CI, and a two-sided Mann–Whitney U test.", ""]
    for a in analyses:
        s = a.sweep
        L += [f"## {a.name}", ""]
        if s.meta.get("description"):
            L += [str(s.meta["description"]).strip(), ""]
        workers = sorted({int(w) for w in a.frame["workers"].dropna().unique()}) if len(a.frame) else []
        n_runs = len(a.frame.drop_duplicates(["trial_dir", "seed"])) if len(a.frame) else 0
        vers = ", ".join(f"{k} {v}" for k, v in s.versions.items()) or "not recorded"
        scale = s.meta.get("scale") or (", ".join(sorted(a.frame["scale"].unique())) if len(a.frame) else "?")
        L += [f"- folder: `{s.path}`",
              f"- spec: `{s.meta.get('spec_file', '?')}`; scale: **{scale}**; "
              f"workers: {', '.join(map(str, workers)) or '?'}",
              f"- {s.n_trial_dirs} trials, {n_runs} runs (trial × seed)",
              f"- versions: {vers}" + _commits(s.meta), ""]
        if a.warnings:
            L += [f"> **warning:** {w}" + "  " for w in a.warnings] + [""]
        if not a.curves:
            L += ["No results yet.", ""]
            continue
        L += ["### Final performance", ""] + [line + "\n" for line in tables.env_lines(a.curves)]
        L += [render.to_markdown(a.summary)]
        if a.factors:
            L += ["### Ablation", "", render.to_markdown(_ablation_rows(a), a.factors, ablation=True)]
        st = stats_text(a)
        if st:
            L += ["### Statistics", "", st]
        figs = [("Learning curves", "curves"), ("Ablation", "ablation_fig"), ("Selection", "selection")]
        for title, key in figs:
            pngs = [p for p in a.files.get(key, []) if p.suffix == ".png"]
            if pngs:
                L += [f"### {title}", ""] + [f"![{title} — {p.stem}]({_rel(p, out)})" for p in pngs] + [""]
    path.write_text("\n".join(L) + "\n")
    return path


def _commits(meta: dict) -> str:
    """'; git commit C', or for a sweep exported in parts each part's commit and seeds."""
    parts = [p for p in meta.get("parts") or [] if isinstance(p, dict) and p.get("git_commit")]
    if len(parts) > 1:
        return "; git commits " + ", ".join(
            f"{p['git_commit'][:12]}" + (f" (seeds {', '.join(map(str, p['seeds']))})" if isinstance(p.get("seeds"), list)
                                        else "") for p in parts)
    return f"; git commit {meta['git_commit']}" if meta.get("git_commit") else ""
