"""Tables → Markdown, LaTeX, CSV: the frames of ``analysis.tables`` as a reader sees them.

Pure formatting: every number is computed before it gets here. The best configuration per env (the
summary's ``best`` column) is bold in Markdown and LaTeX; the CSV keeps the raw numbers.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np
import pandas as pd

from .curves import DASH, FACTOR_NAMES, METHOD_NAMES, fmt_value
from .stats import PairTest

FACTOR_TEX = {"lambda0": r"$\lambda_0$", "eta": r"$\eta$", "fixed_lambda": r"fixed $\lambda$"}


def _num(v: Any, digits: int = 2) -> str:
    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
        return DASH
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    return f"{float(v):.{digits}f}"


def display_table(summary: pd.DataFrame, factors: Sequence[str] = (), ablation: bool = False,
                  tex: bool = False) -> tuple[list[str], list[list[str]], list[bool]]:
    """(header, rows of cells, bold flags) shared by the Markdown and LaTeX renderers."""
    fac_head = [FACTOR_TEX.get(f, FACTOR_NAMES.get(f, f)) if tex else FACTOR_NAMES.get(f, f) for f in factors]
    head = ["env", "method", *fac_head, "final median (IQR)", "best median (epoch)", "AUC of median",
            "epochs to 0.5", "epochs to 0.9", "n seeds", "note"]
    rows, bold = [], []
    for _, d in summary.iterrows():
        method = METHOD_NAMES.get(d["method"], d["method"]) if ablation else d["label"]
        fac = []
        for f in factors:
            s = fmt_value(d[f])
            if tex:
                s = s.replace("∞", r"$\infty$").replace("—", "--")
            fac.append(s)
        iqr = f"{_num(d['final_q25'])}–{_num(d['final_q75'])}" if not tex else f"{_num(d['final_q25'])}--{_num(d['final_q75'])}"
        best_ep = "" if d["best_epoch"] is pd.NA or d["best_epoch"] is None else f" ({int(d['best_epoch'])})"
        cells = [d["env"], method, *fac, (_num(d["final_median"]), f" ({iqr})"),
                 _num(d["best_median"]) + best_ep, _num(d["auc_of_median"]), _num(d["epochs_to_0.5"]), _num(d["epochs_to_0.9"]),
                 str(d["n_seeds"]), d["note"]]
        rows.append(cells)
        bold.append(bool(d.get("best", False)))
    return head, rows, bold


def to_markdown(summary: pd.DataFrame, factors: Sequence[str] = (), ablation: bool = False) -> str:
    head, rows, bold = display_table(summary, factors, ablation)
    lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
    for cells, b in zip(rows, bold):
        out = []
        for c in cells:
            if isinstance(c, tuple):
                c = (f"**{c[0]}**" if b else c[0]) + c[1]
            out.append(str(c).replace("|", "\\|"))
        lines.append("| " + " | ".join(out) + " |")
    return "\n".join(lines) + "\n"


def _tex_escape(s: str) -> str:
    if "$" in s:
        return s
    for a, b in (("\\", r"\textbackslash{}"), ("&", r"\&"), ("%", r"\%"), ("_", r"\_"), ("#", r"\#"),
                 ("λ", r"$\lambda$"), ("η", r"$\eta$"), ("<", r"$<$"), ("—", "--"), ("–", "--")):
        s = s.replace(a, b)
    return s


def to_latex(summary: pd.DataFrame, factors: Sequence[str] = (), ablation: bool = False, caption: str = "") -> str:
    head, rows, bold = display_table(summary, factors, ablation, tex=True)
    lines = [r"\begin{table}[t]", r"\centering", r"\small",
             r"\begin{tabular}{" + "l" * (2 + len(factors)) + "r" * (len(head) - 2 - len(factors) - 1) + "l}",
             r"\toprule", " & ".join(_tex_escape(h) for h in head) + r" \\", r"\midrule"]
    prev_env = None
    for cells, b in zip(rows, bold):
        if prev_env is not None and cells[0] != prev_env:
            lines.append(r"\midrule")
        prev_env = cells[0]
        out = []
        for c in cells:
            if isinstance(c, tuple):
                c = (rf"\textbf{{{c[0]}}}" if b else c[0]) + _tex_escape(c[1])
            else:
                c = _tex_escape(str(c))
            out.append(c)
        lines.append(" & ".join(out) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    if caption:
        lines.append(r"\caption{" + _tex_escape(caption) + "}")
    lines.append(r"\end{table}")
    return "\n".join(lines) + "\n"


def write_table(summary: pd.DataFrame, base: Path, formats: Sequence[str], factors: Sequence[str] = (),
                ablation: bool = False, caption: str = "") -> list[Path]:
    """Write base.md / base.csv / base.tex as asked; the CSV keeps raw numbers (inf as 'inf')."""
    base.parent.mkdir(parents=True, exist_ok=True)
    written = []
    if "md" in formats:
        p = base.with_suffix(".md")
        p.write_text((f"{caption}\n\n" if caption else "") + to_markdown(summary, factors, ablation))
        written.append(p)
    if "csv" in formats:
        p = base.with_suffix(".csv")
        summary.to_csv(p, index=False)
        written.append(p)
    if "tex" in formats:
        p = base.with_suffix(".tex")
        p.write_text(to_latex(summary, factors, ablation, caption))
        written.append(p)
    return written


def pairwise_markdown(pw: pd.DataFrame, lines: Sequence[str]) -> str:
    """The decisions: one table per measure, then the plain sentences."""
    out = []
    if len(pw):
        out += ["| env | measure | X | Y | P(X > Y) (95 % CI) | Mann–Whitney p | Holm p | separated | "
                "seeds for 80 % power |", "|---|---|---|---|---|---|---|---|---|"]
        for r in pw.itertuples(index=False):
            need = DASH if r.separated else seeds_words(r.seeds_needed, r.core_hours_needed)
            out.append(f"| {r.env} | {r.measure} | {r.x} | {r.y} | {r.p_improve:.2f} ({r.lo:.2f}–{r.hi:.2f}) | "
                       f"{r.mann_whitney_p:.3f} | {r.p_holm:.3f} | {'yes' if r.separated else 'no'} | {need} |")
        out.append("")
    out += [f"- {s}" for s in lines]
    return "\n".join(out) + ("\n" if out else "")


def runs_markdown(summary: pd.DataFrame) -> str:
    """Per-run statistics over seeds: mean AUC (95 % bootstrap CI) and epochs to 0.9 (median, CI)."""
    if not len(summary) or "run_auc_mean" not in summary:
        return ""
    out = ["| env | configuration | mean AUC (95 % CI) | epochs to 0.9, median (95 % CI) | reached 0.9 |",
           "|---|---|---|---|---|"]

    def ep(v):
        return "never" if isinstance(v, float) and math.isinf(v) else _num(v, 1)

    for _, d in summary.iterrows():
        out.append(f"| {d['env']} | {d['label']} | {_num(d['run_auc_mean'])} ({_num(d['run_auc_lo'])}–{_num(d['run_auc_hi'])}) | "
                   f"{ep(d['run_epochs_to_0.9_median'])} ({ep(d['run_epochs_to_0.9_lo'])}–{ep(d['run_epochs_to_0.9_hi'])}) | "
                   f"{d['n_reached_0.9']}/{d['n_seeds']} |")
    return "\n".join(out) + "\n"


def stats_markdown(iqm: pd.DataFrame, comps: pd.DataFrame) -> str:
    lines = []
    if len(iqm):
        lines += ["| env | configuration | runs | IQM of final (95 % CI) |", "|---|---|---|---|"]
        for r in iqm.itertuples(index=False):
            lines.append(f"| {r.env} | {r.label} | {r.n_runs} | {r.iqm:.2f} ({r.lo:.2f}–{r.hi:.2f}) |")
        lines.append("")
    if len(comps):
        lines += ["| env | X | Y | P(X > Y) (95 % CI) | Mann–Whitney p | separated |", "|---|---|---|---|---|---|"]
        for r in comps.itertuples(index=False):
            mw = r.mann_whitney_p
            p = DASH if mw is None or (isinstance(mw, float) and math.isnan(mw)) else f"{mw:.3f}"
            lines.append(f"| {r.env} | {r.x} | {r.y} | {r.p_improve:.2f} ({r.lo:.2f}–{r.hi:.2f}) | {p} | "
                         f"{'yes' if r.separated else 'no'} |")
        lines.append("")
        lines += [f"- {s}" for s in comps["statement"]]
        lines.append("")
    return "\n".join(lines)

# --------------------------------------------------------------------------------------
# sentences: a test of X against Y, and what more seeds would cost


def hours_words(h: float) -> str:
    """Core-hours to two significant figures, no exponent: 0.58, 7.9, 170."""
    if not math.isfinite(h):
        return "?"
    return f"{h:.2f}" if h < 1 else f"{h:.1f}" if h < 10 else f"{h:.0f}"


def seeds_words(n: float, hours: float) -> str:
    """"needs ≈ 71 seeds per arm (≈ 0.90 more core-hours)"."""
    if not math.isfinite(n):
        return "no effect to detect (P = 0.5): no number of seeds would separate them"
    h = "" if not math.isfinite(hours) else f" (≈ {hours_words(hours)} more core-hours)"
    return f"needs ≈ {int(n)} seeds per arm{h}"


def comparison_sentence(t: PairTest, where: str = "") -> str:
    """``stats.compare``'s test in words: who beats whom, or that these seeds cannot separate the two, and why
    ("FetchReach-v4: CHER beats HER (5 vs 5 seeds): P(CHER > HER) = 0.92 [0.72, 1.00], Mann–Whitney p = 0.008.")."""
    seeds = f"{t.n_x} vs {t.n_y} seeds" if t.tasks == 1 else f"{t.n_x} vs {t.n_y} runs over {t.tasks} envs"
    pv = f", Mann–Whitney p = {t.p_value:.3f}" if t.p_value is not None else ""
    pre = f"{where}: " if where else ""
    nums = f"P({t.x_name} > {t.y_name}) = {t.p_improve:.2f} [{t.lo:.2f}, {t.hi:.2f}]{pv}"
    if t.separated:
        better, worse = (t.x_name, t.y_name) if t.p_improve > 0.5 else (t.y_name, t.x_name)
        return f"{pre}{better} beats {worse} ({seeds}): {nums}."
    why = []
    if not (t.lo > 0.5 or t.hi < 0.5):
        why.append(f"the {100 * (1 - t.alpha):.0f} % CI includes 0.5")
    if t.p_value is not None and t.p_value >= t.alpha:
        why.append(f"p ≥ {t.alpha:g}")
    return f"{pre}{seeds} cannot separate {t.x_name} from {t.y_name}: {nums} ({' and '.join(why)})."


def family_sentence(t: PairTest, where: str = "") -> str:
    """``stats.decide``'s test of one pair of a Holm family in words, with its exact p and Holm's."""
    pre = f"{where}: " if where else ""
    nums = (f"P({t.x_name} > {t.y_name}) = {t.p_improve:.2f} [{t.lo:.2f}, {t.hi:.2f}], Mann–Whitney p = "
            f"{t.p_value:.3f} ({t.p_method}), Holm-adjusted over {t.family_size} = {t.p_holm:.3f}")
    seeds = f"{t.n_x} vs {t.n_y} seeds"
    if t.separated:
        better, worse = (t.x_name, t.y_name) if t.p_improve > 0.5 else (t.y_name, t.x_name)
        return f"{pre}{better} beats {worse} ({seeds}): {nums}."
    return f"{pre}{seeds} cannot separate {t.x_name} from {t.y_name}: {nums}."
