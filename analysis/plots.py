"""Figures in the style of the paper, written as PNG and PDF (matplotlib, Agg backend).

* ``plot_curves`` — learning curves, median line and IQR band over seeds, one panel per env
  (Fig. 2a, Fig. 3);
* ``plot_ablation`` — one line per value of the swept CHER setting (λ0: Fig. 4, fixed λ: Fig. 5,
  η, variants), the references in black: HER dashed and, for fixed λ, CHER (curriculum) dotted;
  one panel per env (four envs: 2 × 2);
* ``plot_selection`` — the selection scatter of Fig. 2b/c: candidate goals grey, selected red,
  desired green, an early and a late epoch side by side.

Goal projection for the scatter (``project_2d``): 2-D goals as they are; 3-D goals (FetchReach:
the gripper target) onto the table plane, x–y, since the target height varies least and x–y is
what the paper's top-down view shows; higher-dimensional goals (HandReach 15-D, hand manipulate
7-D) onto their first two principal axes, fitted once on all points of both epochs, so the early
and late panels share one projection.
"""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.ticker import MaxNLocator  # noqa: E402
import numpy as np  # noqa: E402

from cher_sweep import metrics as M  # noqa: E402

from .curves import ConfigCurve, _sort_value  # noqa: E402
from .tables import FLOOR_SHOWN, env_floor  # noqa: E402

METHOD_COLORS = {"ddpg": "#7f7f7f", "her": "#1f77b4", "herebp": "#ff7f0e", "cher": "#d62728"}
METRIC_LABELS = {M.TEST_SUCCESS: "median test success rate", M.TRAIN_SUCCESS: "median train success rate"}


def _grid(n: int, max_cols: int = 3, w: float = 4.2, h: float = 3.3):
    # four panels (the hand envs) as 2 × 2, not 3 + 1 with two holes
    cols = 2 if n == 4 else min(n, max_cols)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(w * cols, h * rows + 0.6), squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        fig.delaxes(ax)
    return fig, flat[:n]


def save(fig, base: Path) -> list[Path]:
    base.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for ext in ("png", "pdf"):
        p = base.with_suffix(f".{ext}")
        fig.savefig(p, dpi=130, bbox_inches="tight")
        out.append(p)
    plt.close(fig)
    return out


def _colors(curves: Sequence[ConfigCurve]) -> dict[str, str]:
    """One colour per label: the method's colour when it has a single configuration, else a ramp."""
    labels_by_method: dict[str, list[str]] = {}
    for c in curves:
        ls = labels_by_method.setdefault(c.method, [])
        if c.label not in ls:
            ls.append(c.label)
    out = {}
    ramps = {"cher": "Reds", "her": "Blues", "herebp": "Oranges", "ddpg": "Greys"}
    for m, ls in labels_by_method.items():
        if len(ls) == 1:
            out[ls[0]] = METHOD_COLORS.get(m, "C0")
        else:
            cmap = plt.get_cmap(ramps.get(m, "viridis"))
            for i, lab in enumerate(ls):
                out[lab] = cmap(0.4 + 0.55 * i / max(1, len(ls) - 1))
    return out


def _band(ax, c: ConfigCurve, color, label: str, ls: str = "-", alpha: float = 0.2) -> None:
    if not c.runs.shape[1]:
        return
    ax.plot(c.epochs, c.median, ls, color=color, label=label, lw=1.8)
    ax.fill_between(c.epochs, c.q25, c.q75, color=color, alpha=alpha, lw=0)


def _style(ax, env: str, metric: str, first: bool, floor: float = math.nan) -> None:
    ax.set_title(env, fontsize=10)
    if metric == M.TEST_SUCCESS and floor >= FLOOR_SHOWN:
        # HandReach: a policy that holds still scores this; read the curves against it.
        ax.axhline(floor, color="grey", lw=0.9, ls="-.", label="goals met at reset")
    ax.set_xlabel("epoch")
    if first:
        ax.set_ylabel(METRIC_LABELS.get(metric, metric))
    if metric.endswith("success_rate"):
        ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))


def _legend(fig, axes, panel_cols: int = 1) -> None:
    handles, labels = {}, []
    for ax in axes:
        for h, lab in zip(*ax.get_legend_handles_labels()):
            if lab not in handles:
                handles[lab] = h
                labels.append(lab)
    if labels:
        longest = max(map(len, labels))
        # one panel of long labels: one column, so that the legend is no wider than the panel it explains
        per = 1 if longest > 30 and panel_cols == 1 else 2 if longest > 12 else 3
        ncol = max(1, min(len(labels), per * panel_cols))
        fig.legend([handles[lab] for lab in labels], labels, loc="upper center", ncol=ncol, frameon=False,
                   bbox_to_anchor=(0.5, 0.0), fontsize=9)


def _finish_panels(fig, axes, title: str):
    """Title, layout and one shared legend below the panels of a curves-style figure."""
    if title:
        # wrapped to the figure's width (≈ 0.55 em a character): a one-line title wider than its panels
        # would set the image's width and shrink them
        fig.suptitle(textwrap.fill(title, max(40, int(fig.get_figwidth() * 72 / (11 * 0.55)))), fontsize=11)
    fig.tight_layout()
    _legend(fig, axes, min(len(axes), 3))
    return fig


def plot_curves(curves: Sequence[ConfigCurve], base: Path, metric: str = M.TEST_SUCCESS,
                title: str = "") -> list[Path]:
    """Median and IQR band over seeds, one panel per env. Returns the PNG and PDF paths."""
    return save(fig_curves(curves, metric, title), base)


def fig_curves(curves: Sequence[ConfigCurve], metric: str = M.TEST_SUCCESS, title: str = ""):
    """The figure of ``plot_curves``: one axes per env."""
    envs = list(dict.fromkeys(c.env for c in curves))
    fig, axes = _grid(len(envs))
    colors = _colors(curves)
    for i, (env, ax) in enumerate(zip(envs, axes)):
        for c in (c for c in curves if c.env == env):
            n = f" (n={len(c.runs)})" if len(c.runs) != 5 else ""
            _band(ax, c, colors[c.label], c.label + n if len(envs) == 1 else c.label)
        _style(ax, env, metric, i == 0, env_floor(curves, env))
    return _finish_panels(fig, axes, title)


def plot_ablation(curves: Sequence[ConfigCurve], base: Path, metric: str = M.TEST_SUCCESS,
                  method: str = "cher", reference: str = "her", title: str = "") -> list[Path]:
    """One line per configuration of ``method`` (ordered by the varying settings), the ``reference``
    method dashed; one panel per env (Fig. 4: λ0, Fig. 5: fixed λ)."""
    return save(fig_ablation(curves, metric, method, reference, title), base)


def fig_ablation(curves: Sequence[ConfigCurve], metric: str = M.TEST_SUCCESS, method: str = "cher",
                 reference: str = "her", title: str = ""):
    """The figure of ``plot_ablation``: one axes per env where ``method`` ran."""
    envs = list(dict.fromkeys(c.env for c in curves if c.method == method))
    fig, axes = _grid(len(envs))
    for i, (env, ax) in enumerate(zip(envs, axes)):
        cs = sorted((c for c in curves if c.env == env and c.method == method),
                    key=lambda c: tuple(_sort_value(v) for v in c.factors.values()))
        # Fig. 5: with fixed-λ values ablated, the method's curriculum runs are a reference, drawn black dotted.
        if any(c.key.get("lambda_schedule") == "fixed" for c in cs):
            for c in (c for c in cs if c.key.get("lambda_schedule") not in ("fixed", "")):
                _band(ax, c, "black", c.label, ls=":", alpha=0.06)  # "CHER (curriculum)"
            cs = [c for c in cs if c.key.get("lambda_schedule") == "fixed"]
        # An ordered sweep of one factor reads as a ramp; many unordered switches need distinct hues.
        tab = len(cs) > 6
        cmap = plt.get_cmap("tab20" if tab else "viridis")
        for j, c in enumerate(cs):
            lab = c.label.split(" ", 1)[1] if " " in c.label else c.label  # the label without its method
            _band(ax, c, cmap(j % 20) if tab else cmap(0.05 + 0.85 * j / max(1, len(cs) - 1)), lab, alpha=0.12)
        for c in (c for c in curves if c.env == env and c.method == reference):
            _band(ax, c, "black", c.label, ls="--", alpha=0.06)
        _style(ax, env, metric, i == 0, env_floor(curves, env))
    return _finish_panels(fig, axes, title)


def project_2d(points: Sequence[np.ndarray]) -> tuple[list[np.ndarray], tuple[str, str]]:
    """points: arrays (n_i, dg) → the same arrays as (n_i, 2), and the axis labels (module docstring)."""
    dg = points[0].shape[1]
    if dg == 1:
        return [np.c_[p, np.zeros(len(p))] for p in points], ("goal", "")
    if dg <= 3:
        return [np.asarray(p, float)[:, :2] for p in points], ("x", "y")
    allp = np.concatenate(points).astype(float)
    mu = allp.mean(0)
    _, s, vt = np.linalg.svd(allp - mu, full_matrices=False)
    var = s ** 2 / max(1e-12, (s ** 2).sum())
    return ([(np.asarray(p, float) - mu) @ vt[:2].T for p in points],
            (f"PC1 ({100 * var[0]:.0f} %)", f"PC2 ({100 * var[1]:.0f} %)"))


def plot_selection(snaps: Sequence[dict[str, np.ndarray]], base: Path, title: str = "") -> list[Path]:
    """One panel per snapshot (early, late): candidates grey, selected red, desired green.

    snaps: dicts with candidates (C, dg), selected (C,) bool, desired (C, dg), epoch."""
    return save(fig_selection(snaps, title), base)


def fig_selection(snaps: Sequence[dict[str, np.ndarray]], title: str = ""):
    """The figure of ``plot_selection``: one axes per snapshot."""
    pts = []
    for s in snaps:
        pts += [s["candidates"], s["desired"]]
    proj, (xl, yl) = project_2d(pts)
    fig, axes = plt.subplots(1, len(snaps), figsize=(4.2 * len(snaps), 4.0), squeeze=False)
    axes = axes.ravel()
    allp = np.concatenate(proj)
    pad = 0.05 * (allp.max(0) - allp.min(0) + 1e-9)
    lo, hi = allp.min(0) - pad, allp.max(0) + pad
    for k, (s, ax) in enumerate(zip(snaps, axes)):
        cand, des = proj[2 * k], proj[2 * k + 1]
        sel = np.asarray(s["selected"], bool)
        # Transitions of one episode share its desired goal: say how many distinct ones there are.
        n_des = len(np.unique(np.round(np.asarray(s["desired"], float), 6), axis=0))
        ax.scatter(cand[~sel, 0], cand[~sel, 1], s=12, c="#b0b0b0", label="candidates", zorder=1)
        ax.scatter(cand[sel, 0], cand[sel, 1], s=14, c="#d62728", label="selected", zorder=2)
        ax.scatter(des[:, 0], des[:, 1], s=22, c="#2ca02c", marker="x", label=f"desired goals ({n_des} distinct)",
                   zorder=3)
        ax.set_title(f"epoch {int(s['epoch'])}  ({sel.sum()}/{len(sel)} selected)", fontsize=10)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_xlabel(xl)
        if k == 0:
            ax.set_ylabel(yl)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8, framealpha=0.8)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout()
    return fig


OUTCOME_COLORS = {"supported": "#2ca02c", "contradicted": "#d62728", "not supported": "#d62728",
                  "no large gain": "#9467bd", "cannot tell": "#7f7f7f", "open": "#b0b0b0"}


def plot_effects(rows: Sequence[tuple[str, str, float, float, float, bool, str]], path: Path, title: str = "") -> Path:
    """A forest plot of effects in success-rate units: rows (group, check, X − Y, lo, hi, exploratory,
    outcome), grouped under a bold line per group (a claim and env with its verdict), each a point and its
    CI coloured by outcome; an exploratory one (a sweep's test) hollow and dashed; a NaN lo and hi, the
    point alone. The 0 line is no difference. Written as PNG at ``path``."""
    items: list[tuple[str, tuple | None]] = []
    for g in dict.fromkeys(r[0] for r in rows):
        items.append((g, None))
        items += [(f"{r[1]}: {r[6]}", r) for r in rows if r[0] == g]
    n = len(items)
    fig, ax = plt.subplots(figsize=(9, 0.8 + 0.26 * n))
    ax.axvline(0.0, color="black", lw=0.8, zorder=1)
    labels = []
    for i, (label, r) in enumerate(items):
        y = n - 1 - i
        labels.append(label)
        if r is None:
            continue
        _, _, est, lo, hi, exploratory, outcome = r
        color = OUTCOME_COLORS.get(outcome, "#7f7f7f")
        ax.plot([lo, hi], [y, y], color=color, lw=2, ls="--" if exploratory else "-", zorder=2)
        ax.plot([est], [y], "o", ms=6, zorder=3, color=color, mfc="white" if exploratory else color)
    ax.set_yticks(range(n))
    ax.set_yticklabels(list(reversed(labels)), fontsize=7)
    for tick, (_, r) in zip(ax.get_yticklabels(), reversed(items)):
        if r is None:
            tick.set_fontweight("bold")
    ax.set_ylim(-0.7, n - 0.3)
    from matplotlib.lines import Line2D

    seen = list(dict.fromkeys(r[6] for r in rows))
    handles = [Line2D([], [], color=OUTCOME_COLORS.get(o, "#7f7f7f"), marker="o", lw=2, label=o) for o in seen]
    handles += [Line2D([], [], color="black", marker="o", lw=2, label="a plan (repeated CI)"),
                Line2D([], [], color="black", marker="o", mfc="white", lw=2, ls="--", label="a sweep (exploratory)")]
    ax.legend(handles=handles, fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), frameon=False)
    ax.set_xlabel("X − Y, success rate (per-run AUC, or final success)")
    if title:
        ax.set_title(textwrap.fill(title, 120), fontsize=8)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path
