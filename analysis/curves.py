"""Runs → ``ConfigCurve``: the data model every table reads.

A configuration is one (sweep, env, method, whatever else varies) with its seeds' curves on the epochs
every seed reached; ``config_curves`` groups a tidy frame into them and names each (``_label``: "CHER
λ0=0.5", by the factors where it departs from the authors' defaults or its peers).
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
import pandas as pd

from cher_sweep import metrics as M
from cher_sweep.config import PAPER_ENVS, CherConfig

from . import stats

METHOD_ORDER = {"ddpg": 0, "her": 1, "herebp": 2, "cher": 3}
# The paper's env order, by task: an id's prefix before its goal variant and version (RotateXYZ, Full, -v1),
# so that another version or goal variant of a task sorts with it.
ENV_ORDER = {re.sub(r"(Rotate\w*|Full)?(-v\d+)?$", "", e): i for i, e in enumerate(PAPER_ENVS)}
METHOD_NAMES = {"ddpg": "DDPG", "her": "HER", "herebp": "HEREBP", "cher": "CHER"}
FACTOR_NAMES = {"cher_variant": "variant", "lambda_schedule": "schedule", "lambda0": "λ0", "eta": "η",
                "fixed_lambda": "fixed λ", "workers": "workers", "scale": "scale",
                "cher.lambda_growth_per_epoch": "λ growth/epoch"}
CURRICULUM = "(curriculum)"  # CHER with a λ schedule where fixed-λ values are ablated (Fig. 5's reference)
DASH = "—"


@dataclass
class ConfigCurve:
    """One configuration's runs on the common epochs."""

    key: dict[str, Any]  # config column → value
    label: str  # e.g. "CHER λ0=0.5"
    factors: dict[str, Any]  # the config columns that vary within (sweep, env, method) → value
    epochs: np.ndarray  # (E,) common epochs (every run has a value)
    runs: np.ndarray  # (runs, E)
    run_ids: list[tuple[str, int]]  # (trial_dir, seed) per run
    epochs_planned: int
    n_unfinished: int
    n_repeated_seeds: int = 0  # runs dropped because their seed already ran in this configuration
    final_epochs: int = 1  # "final" = the mean over each run's last final_epochs common epochs
    metric: str = M.TEST_SUCCESS
    dropped: list[tuple[str, int, int]] = field(default_factory=list)  # (trial_dir, seed, last epoch) left out
    # Mean share of test goals met at reset (test/met_at_reset), the score of a policy that holds still;
    # NaN where the runs predate that metric.
    floor: float = math.nan
    run_time_s: np.ndarray = field(default_factory=lambda: np.empty(0))  # (runs,) each run's core seconds (load.core_s)
    median: np.ndarray = field(init=False)
    q25: np.ndarray = field(init=False)
    q75: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.median, self.q25, self.q75 = stats.median_iqr(self.runs)

    @property
    def env(self) -> str:
        return self.key["env"]

    @property
    def method(self) -> str:
        return self.key["method"]

    @property
    def sweep(self) -> str:
        return self.key["sweep"]

    @property
    def final(self) -> np.ndarray:
        """(runs,) "final" values: at the final common epoch, or (final_epochs = k > 1) the mean over
        the last k common epochs."""
        return stats.final_score(self.runs, self.final_epochs)

    def final_at(self, epoch: int) -> np.ndarray:
        """(runs,) "final" values with ``epoch`` as the last one (the window ends there)."""
        i = int(np.flatnonzero(self.epochs == epoch)[0])
        return stats.final_score(self.runs[:, : i + 1], self.final_epochs)

    def auc_at(self, epoch: int) -> np.ndarray:
        """(runs,) each run's AUC over the common epochs up to and including ``epoch``."""
        return stats.run_auc(self.runs[:, : int(np.flatnonzero(self.epochs == epoch)[0]) + 1])

    def measure_at(self, measure: str, epoch: int) -> np.ndarray:
        """(runs,) "final" (``final_at``) or "auc" (``auc_at``) with ``epoch`` as the last epoch."""
        return self.final_at(epoch) if measure == "final" else self.auc_at(epoch)

    @property
    def auc_runs(self) -> np.ndarray:
        """(runs,) each run's AUC over the common epochs (the mean of its curve)."""
        return stats.run_auc(self.runs)


def fmt_value(v: Any) -> str:
    """A factor value for labels: inf → ∞, 1e-4 stays compact, empty → —."""
    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)) or (isinstance(v, str) and v == ""):
        return DASH
    if isinstance(v, (float, np.floating)):
        if math.isinf(v):
            return "∞" if v > 0 else "-∞"
        return f"{v:g}"
    return str(v)


def _isnan(v: Any) -> bool:
    return isinstance(v, float) and math.isnan(v)


def _sort_value(v: Any) -> tuple:
    if v is None or _isnan(v) or v == "":
        return (2, 0, "")
    if isinstance(v, (int, float, np.integer, np.floating)):
        return (0, float(v), "")
    try:  # extra config columns hold display strings: "7.752" < "7.153e+08" by value
        return (0, float(str(v)), "")
    except ValueError:
        return (1, 0, str(v))


def config_curves(df: pd.DataFrame, metric: str = M.TEST_SUCCESS,
                  config_columns: Sequence[str] | None = None, final_epochs: int = 1,
                  drop_runs: Iterable[tuple[str, int]] = ()) -> list[ConfigCurve]:
    """Group the frame into configurations and pivot each to (runs × common epochs).

    final_epochs: "final" is the mean over each run's last that many common epochs (1: the last
    epoch). drop_runs: (trial_dir, seed) runs to leave out, e.g. ``failed_runs``: a run that stopped
    for good would otherwise cut its configuration's common epochs short; they are listed in
    ``ConfigCurve.dropped`` (and ``seed_warnings``).
    """
    from .load import CONFIG_COLUMNS, core_s

    cols = [c for c in (config_columns or CONFIG_COLUMNS) if c in df.columns]
    if metric not in df.columns:
        raise KeyError(metric)
    d = df[df[metric].notna()]
    drop = {(str(t), int(sd)) for t, sd in drop_runs}
    out: list[ConfigCurve] = []
    for key_vals, g in d.groupby(cols, sort=False, dropna=False):
        dropped: list[tuple[str, int, int]] = []
        if drop:
            run_key = list(zip(g["trial_dir"].astype(str), g["seed"].astype(int)))
            gone = np.array([k in drop for k in run_key])
            if gone.any():
                last_ep = g[gone].groupby(["trial_dir", "seed"])[M.EPOCH].max()
                dropped = [(str(t), int(sd), int(e)) for (t, sd), e in last_ep.items()]
                g = g[~gone]
                if not len(g):
                    continue
        key = dict(zip(cols, key_vals))
        wide = g.pivot_table(index=["trial_dir", "seed"], columns=M.EPOCH, values=metric, aggfunc="last")
        wide = wide.reindex(columns=sorted(wide.columns))
        # The same seed twice in one configuration (e.g. HER trained once per λ0 value of a grid, where λ0
        # does not apply): the runs repeat each other, so count that seed once.
        dup = wide.index.get_level_values("seed").duplicated()
        n_dup = int(dup.sum())
        wide = wide[~dup]
        times = core_s(g).groupby([g["trial_dir"], g["seed"]]).max().reindex(wide.index).to_numpy(float)
        vals = wide.to_numpy(float)
        common = ~np.isnan(vals).any(axis=0)
        # Common epochs: the prefix every run has reached (a run missing a middle epoch cuts there).
        n_common = int(np.argmin(common)) if not common.all() else len(common)
        epochs = np.asarray(wide.columns[:n_common], dtype=int)
        last = g.groupby(["trial_dir", "seed"])[M.EPOCH].max().reindex(wide.index)
        planned = (int(pd.to_numeric(g["epochs_planned"], errors="coerce").max()) if g["epochs_planned"].notna().any()
                   else int(last.max()))
        met = g[M.TEST_MET_AT_RESET] if M.TEST_MET_AT_RESET in g.columns else pd.Series(dtype=float)
        floor = float(met.mean()) if met.notna().any() else math.nan
        out.append(ConfigCurve(key=key, label="", factors={}, epochs=epochs, runs=vals[:, :n_common],
                               run_ids=[(str(a), int(b)) for a, b in wide.index], epochs_planned=planned,
                               n_unfinished=int((last < planned).sum()), n_repeated_seeds=n_dup,
                               final_epochs=int(final_epochs), dropped=dropped, metric=metric, floor=floor,
                               run_time_s=times))
    _label(out, cols)
    out.sort(key=lambda c: (c.sweep, env_rank(c.env), c.env, METHOD_ORDER.get(c.method, 9), c.method,
                            tuple(_sort_value(v) for v in c.factors.values())))
    return out


# The default CHER, cher_sweep.config.CherConfig() less η (derived from the budget). A configuration is
# named by the factors where it departs from it, so the base CHER reads "CHER" in every sweep.
CHER_DEFAULTS: Mapping[str, Any] = MappingProxyType(
    {f.name: f.default for f in dataclasses.fields(CherConfig) if f.name != "eta"})


def _cher_defaults() -> dict[str, Any]:
    """``CHER_DEFAULTS`` as factor column → value: the provenance columns and the dotted config keys."""
    out: dict[str, Any] = {f"cher.{k}": v for k, v in CHER_DEFAULTS.items()}
    out.update({"cher_variant": CHER_DEFAULTS["variant"], "lambda_schedule": CHER_DEFAULTS["lambda_schedule"],
                "lambda0": CHER_DEFAULTS["lambda0"], "fixed_lambda": math.nan})  # fixed_lambda: empty unless fixed
    return out


def _is_default(value: Any, default: Any) -> bool:
    """Equal as displayed, or as numbers within rounding (a spec writes the authors' growth as 1.2274)."""
    a, b = fmt_value(value), fmt_value(default)
    if a == b:
        return True
    try:
        return math.isclose(float(a), float(b), rel_tol=1e-4)
    except ValueError:
        return False


def _label(curves: list[ConfigCurve], cols: Sequence[str]) -> None:
    # η last: under the per-epoch form it follows from the budget and the switches before it (λ's
    # growth per epoch, the sampler calls that cher.select_normalizer adds), so it labels a
    # configuration only when nothing else tells it apart.
    factor_cols = [c for c in cols if c not in ("sweep", "env", "method", "eta")] + (["eta"] if "eta" in cols else [])
    by: dict[tuple, list[ConfigCurve]] = {}
    for c in curves:
        by.setdefault((c.sweep, c.env, c.method), []).append(c)
    # A factor varies for a method when it takes two values within any (sweep, env, method).
    varying: dict[tuple, list[str]] = {}
    for (sw, _env, m), cs in by.items():
        vs = varying.setdefault((sw, m), [])
        for f in factor_cols:
            vals = {fmt_value(c.key[f]) for c in cs}
            if len(vals) > 1 and f not in vs:
                vs.append(f)
    # Drop a factor that the ones before it already determine (the paper variant brings its own λ
    # schedule: "variant=paper" says it all).
    for (sw, m), vs in varying.items():
        cs = [c for c in curves if c.sweep == sw and c.method == m]
        kept: list[str] = []
        for f in vs:
            before = {tuple(fmt_value(c.key[k]) for k in kept) for c in cs}
            after = {tuple(fmt_value(c.key[k]) for k in kept + [f]) for c in cs}
            if len(after) > len(before):
                kept.append(f)
        vs[:] = [f for f in factor_cols if f in kept]
    # A factor where most configurations share one value (one switch at a time from a base, as in
    # cher_variants) is named only where a configuration departs from that value.
    usual: dict[tuple, dict[str, str]] = {}
    for (sw, m), vs in varying.items():
        cs = [c for c in curves if c.sweep == sw and c.method == m]
        n_configs = len({(c.env, tuple(fmt_value(c.key[f]) for f in vs)) for c in cs})
        for f in vs:
            counts = pd.Series([fmt_value(c.key[f]) for c in cs]).value_counts()
            if counts.iloc[0] * 2 > len(cs) and n_configs > 2:
                usual.setdefault((sw, m), {})[f] = str(counts.index[0])
    defaults = _cher_defaults()
    for c in curves:
        fs = [f for f in factor_cols if f in varying[(c.sweep, c.method)]]
        c.factors = {f: c.key[f] for f in fs}
        base = usual.get((c.sweep, c.method), {})
        known = defaults if c.method == "cher" else {}
        shown = [f for f in fs if not (_is_default(c.key[f], known[f]) if f in known else base.get(f) == fmt_value(c.key[f]))]
        if fs and not shown and not all(f in known for f in fs):  # the base of a factor with no known default
            shown = fs[:1]
        if "fixed_lambda" in shown and c.key.get("lambda_schedule") == "fixed":
            shown = [f for f in shown if f != "lambda_schedule"]  # "fixed λ=0.1" says the schedule is fixed
        # Stop once the factors named so far single the configuration out ("variant=paper" brings
        # its own schedule, proximity, …).
        peers = by[(c.sweep, c.env, c.method)]
        for n in range(1, len(shown)):
            if sum(all(fmt_value(o.key[f]) == fmt_value(c.key[f]) for f in shown[:n]) for o in peers) == 1:
                shown = shown[:n]
                break
        name = METHOD_NAMES.get(c.method, c.method)
        c.label = name + ("" if not shown else " " + ", ".join(
            f"{FACTOR_NAMES.get(f, f.split('.')[-1])}={fmt_value(c.key[f])}" for f in shown))
        if c.key.get("lambda_schedule") not in ("fixed", "") and any(
                o.key.get("lambda_schedule") == "fixed" for o in peers):
            c.label += f" {CURRICULUM}"


def env_rank(env: str) -> int:
    return next((i for prefix, i in ENV_ORDER.items() if env.startswith(prefix)), len(ENV_ORDER))


def varying_factors(curves: Iterable[ConfigCurve]) -> list[str]:
    seen: list[str] = []
    for c in curves:
        for f in c.factors:
            if f not in seen:
                seen.append(f)
    return seen
