"""Several sweep folders read as one sweep (``python -m analysis --pool NAME``).

The seeds of one configuration often lie in several folders: a plan's looks (``reports/data/<plan>/lookK/``),
the sweep that ran before the plan was written, a second sweep of one arm alone. ``pool`` relabels every row
with one sweep name, so each configuration is one set of seeds in the tables, the statistics and the figures.

A run (configuration × seed) found in more than one folder is read once. The copy with the most epochs is
kept, since a shorter one was stopped; between copies of equal length, the folder named later wins, as a
newer run is listed after an older one. A warning names every copy left out, so a pooled table never counts
a seed twice without saying so.

A pool of a plan's looks is for the figure and the descriptive tables: it makes no pairwise decisions
(``Sweep.decided_by``), since fixed-sample tests of seeds added look by look would overstate them and give a
pair a second verdict beside the plan's ``decision.md``; a warning and its ``stats.md`` say so. A look that
its ``looks.json`` has not recorded yet (one under way, its finished trials committed as they end) is left
out, with a warning, until it is recorded: the pool shows the runs the plan has looked at, as the plan's own
figure does, and its committed tables stay what they were while a look fills in.
"""

from __future__ import annotations

import re
from pathlib import Path

from cher_sweep import metrics as M
from cher_sweep.layout import LOOKS_FILE

from .load import AnalysisError, Results, Sweep, sweep_warnings
from .looks import read_state

NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def check_name(name: str) -> str:
    """The pooled sweep's name is a folder under ``--out``: one plain path component."""
    if not NAME.fullmatch(name) or name in (".", ".."):
        raise AnalysisError(f"--pool: got {name!r}; allowed: a folder name of letters, digits, '_', '.' and '-' "
                            f"(it names <out>/{name}/)")
    return name


def pool(results: Results, name: str) -> Results:
    """``results`` with every folder's rows under one sweep called ``name``, each run once (see the module)."""
    check_name(name)
    results, pending = _recorded_looks_only(results, name)
    df = results.frame.copy()
    config = [c for c in results.config_columns if c != "sweep"]
    order = {str(s.path): i for i, s in enumerate(results.sweeps)}
    runs = (df.groupby(["trial_dir", "seed"], sort=False, dropna=False)
              .agg(epochs=(M.EPOCH, "max"), **{c: (c, "first") for c in config})
              .reset_index())
    runs["folder"] = [order.get(str(Path(t).parent), -1) for t in runs["trial_dir"]]
    runs = runs.sort_values(["epochs", "folder"], kind="stable")
    keep = ~runs.duplicated(config + ["seed"], keep="last")
    warnings = []
    for _, group in runs.groupby(config + ["seed"], sort=False, dropna=False):
        if len(group) < 2:
            continue
        kept = group.iloc[-1]
        left = [f"{r.trial_dir} ({r.epochs} epochs)" for r in group.iloc[:-1].itertuples()]
        warnings.append(f"{name}: {kept['env']} {kept['method']} seed {kept['seed']} is in {len(group)} folders: "
                        f"kept {kept['trial_dir']} ({kept['epochs']} epochs), left out {', '.join(left)}")
    wanted = set(zip(runs.loc[keep, "trial_dir"], runs.loc[keep, "seed"]))
    dropped = set(zip(runs.loc[~keep, "trial_dir"], runs.loc[~keep, "seed"]))
    df = df[[(t, s) in wanted for t, s in zip(df["trial_dir"], df["seed"])]].copy()
    df["sweep"] = name
    sweeps = results.sweeps
    scales = {s.meta.get("scale") for s in sweeps if s.meta.get("scale")}
    meta = {"name": name, "scale": scales.pop() if len(scales) == 1 else "",
            "description": "pooled from " + ", ".join(f"`{s.path}`" for s in sweeps),
            "spec_file": ", ".join(sorted({str(s.meta.get("spec_file", "?")) for s in sweeps}))}
    # The pooled sweep's provenance lists exactly its runs, so a copy left out is not reported missing.
    prov = {t: {**p, "seeds": [x for x in p.get("seeds") or [] if (t, x) not in dropped]}
            for s in sweeps for t, p in s.provenance.items()}
    merged = Sweep(path=Path(sweeps[0].path).parent, name=name, meta=meta,
                   n_trial_dirs=sum(s.n_trial_dirs for s in sweeps),
                   trials_without_curves=sorted(t for s in sweeps for t in s.trials_without_curves),
                   errored_trials=sorted(t for s in sweeps for t in s.errored_trials), provenance=prov)
    df = df.reset_index(drop=True)
    merged.decided_by = _plans(sweeps)
    # Recomputed on the pooled runs: a folder's "unfinished" run that a longer copy replaced is not one.
    merged.warnings = sweep_warnings(merged, df) + warnings + pending + [
        f"{name}: pools the looks of plan {p}, which decides these pairs (its decision.md): no pairwise decisions "
        f"here, as fixed-sample tests of seeds added look by look would overstate them" for p in merged.decided_by]
    return Results(frame=df, sweeps=[merged], extra_columns=list(results.extra_columns))


def _look(s: Sweep) -> tuple[Path, int] | None:
    """(the plan's data folder, K) for a look's export ``<data>/<plan>/lookK/<sweep>`` beside its looks.json."""
    m = re.fullmatch(r"look(\d+)", Path(s.path).parent.name)
    plan_dir = Path(s.path).parent.parent
    return (plan_dir, int(m.group(1))) if m and (plan_dir / LOOKS_FILE).is_file() else None


def _plans(sweeps: list[Sweep]) -> tuple[str, ...]:
    """The plans whose looks are among ``sweeps``."""
    return tuple(sorted({look[0].name for s in sweeps if (look := _look(s))}))


def _recorded_looks_only(results: Results, name: str) -> tuple[Results, list[str]]:
    """``results`` less the folders of looks their plan has not recorded yet, and a warning for each."""
    recorded: dict[Path, int] = {}
    keep, warnings = [], []
    for s in results.sweeps:
        look = _look(s)
        if look is not None and look[0] not in recorded:  # one read per plan, not per look folder
            recorded[look[0]] = len(read_state(look[0] / LOOKS_FILE)["looks"])
        if look is not None and look[1] > recorded[look[0]]:
            warnings.append(f"{name}: left out {s.path}: look {look[1]} of plan {look[0].name} is not recorded "
                            f"yet (its looks.json holds {recorded[look[0]]}); its runs join once it is")
        else:
            keep.append(s)
    if len(keep) == len(results.sweeps):
        return results, []
    if not keep:
        raise AnalysisError(f"--pool {name}: every folder is a look its plan has not recorded yet: nothing to pool")
    folders = {str(s.path) for s in keep}
    frame = results.frame[[str(Path(t).parent) in folders for t in results.frame["trial_dir"]]]
    return Results(frame=frame, sweeps=keep, extra_columns=list(results.extra_columns)), warnings
