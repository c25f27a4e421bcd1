"""The runs a plan counts: per arm, its finished runs by seed, with the measures its looks test.

An arm's runs lie in its ``existing`` sources (their listed seeds only), in the looks exported under
``<data>/<plan>/look<k>/``, and in the look under way's Tune folder under ``<storage>``. A run counts
once it trained every planned epoch; a diverged run counts at ``DIVERGED_VALUE`` on every measure.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from cher_sweep.metrics import CPU_TIME_S

from .export import export_sweep
from .load import AnalysisError, core_s, diverged_runs, load_sweeps
from .plan_file import Arm, Plan, PlanError, seed_ranges
from .stats import final_score, run_auc


@dataclass(frozen=True)
class RunValue:
    seed: int
    auc: float
    final: float
    time_s: float  # core seconds (analysis.load.core_s): its CPU time, else wall time
    where: str
    cpu_measured: bool = False  # time_s is its CPU time (runs begun before cpu_time_s have wall time only)
    diverged: bool = False  # it diverged (provenance.json lists it): counted at DIVERGED_VALUE on every measure


def mean_trial_s(runs: Mapping[Any, RunValue]) -> float | None:
    """The mean core seconds of a trial over ``runs``: of those that measured their CPU time alone when
    there are any (a wall time taken beside other trials overstates the cost); None without runs."""
    cpu = [r.time_s for r in runs.values() if r.cpu_measured]
    times = cpu or [r.time_s for r in runs.values()]
    return sum(times) / len(times) if times else None


# What a diverged run counts as, on AUC and final success alike: the lowest a success rate can be, so it
# ranks last. A diverged trial stops and is never retried; left out, its look would never be complete, and
# counting only the runs that did not diverge would favour the method that diverges (docs/deciding.md).
DIVERGED_VALUE = 0.0


def finished_runs(folder: str | Path, gid: str | tuple[str, ...], tolerant: bool = False) -> dict[int, RunValue]:
    """The runs of configuration ``gid`` (or of any of these ids) in one sweep folder (exported or Tune's) that trained every
    planned epoch, by seed. A missing folder holds none; a folder analysis refuses (an impossible value)
    is a PlanError naming it, unless ``tolerant`` (a Tune folder still being written)."""
    folder = Path(folder)
    if not folder.is_dir():
        return {}
    try:
        res = load_sweeps([folder])
        df = res.frame
    except AnalysisError as e:
        if tolerant:
            return {}  # a Tune folder under way: nothing readable yet (no trial has written its first epoch)
        # committed data the plan counts (a source, a look's export): an impossible value there is refused,
        # never read as "no runs", which would retrain every seed of the arm
        raise PlanError("(data)", str(folder), f"cannot be counted: {e}", "") from None
    if df.empty or "group_id" not in df:
        return {}
    df = df[df["group_id"].isin([gid] if isinstance(gid, str) else list(gid))]
    diverged = {(str(r["trial_dir"]), int(r["seed"])) for s in res.sweeps for r in diverged_runs(s)
                if isinstance(r.get("seed"), int)}
    out: dict[int, RunValue] = {}
    for (trial, seed), d in df.sort_values("epoch").groupby(["trial_dir", "seed"]):
        planned = int(d["epochs_planned"].iloc[0])
        cpu = CPU_TIME_S in d and bool(d[CPU_TIME_S].notna().all())
        if (str(trial), int(seed)) in diverged:
            out[int(seed)] = RunValue(int(seed), DIVERGED_VALUE, DIVERGED_VALUE, float(core_s(d).max()), str(trial),
                                      cpu, diverged=True)
            continue
        if int(d["epoch"].max()) < planned or len(d) < planned:
            continue  # stopped short: not finished, so it is trained again
        curve = d["test/success_rate"].to_numpy(float)[None, :]  # (1, epochs): stats' measures of one run
        out[int(seed)] = RunValue(int(seed), float(run_auc(curve)[0]), float(final_score(curve)[0]),
                                  float(core_s(d).max()), str(trial), cpu)
    return out


def look_dir(root: Path, plan: Plan, k: int) -> Path:
    return root / plan.name / f"look{k}"


def arm_runs(plan: Plan, arm: Arm, data: Path, looks_done: int, storage: Path | None = None) -> dict[int, RunValue]:
    """Every finished run of the arm the plan may count: its ``existing`` sources (their listed seeds
    only), the looks exported so far, and (``storage``) the look under way's Tune folder, whose finished
    trials a session may have left unexported."""
    runs: dict[int, RunValue] = {}
    for s in arm.existing:
        for seed, r in finished_runs(s.data, arm.ids).items():
            if seed in s.seeds:
                runs.setdefault(seed, r)
    for k in range(1, looks_done + 2):  # the looks recorded, and the one under way
        for seed, r in finished_runs(look_dir(data, plan, k) / arm.spec_name, arm.ids).items():
            if seed in plan.seeds:
                runs.setdefault(seed, r)
    if storage is not None:
        for seed, r in finished_runs(look_dir(storage, plan, looks_done + 1) / arm.spec_name, arm.ids,
                                     tolerant=True).items():
            if seed in plan.seeds:
                runs.setdefault(seed, r)
    return runs


def export_look(plan: Plan, arm: Arm, storage: Path, data: Path, k: int, finished_only: bool = False,
                quiet: bool = False) -> Path | None:
    """Export look ``k``'s Tune folder of ``arm`` to ``<data>/<plan>/look<k>/``, keeping the trials an
    earlier part of the look exported there: a session that ends mid-look leaves its finished trials
    exported, and the next one, on a fresh machine, trains the rest into a fresh storage folder.
    ``finished_only``: only the trials that finished (while the look trains). Returns the export's folder,
    None where nothing was written."""
    src = look_dir(storage, plan, k) / arm.spec_name
    if not src.is_dir():
        return None
    dest, n = export_sweep(src, look_dir(data, plan, k), finished_only=finished_only, merge=True)
    if n == 0:
        return None
    if not quiet:
        print(f"exported: {src} → {dest} ({n} trials)", file=sys.stderr)
    return dest


# --------------------------------------------------------------------------------------
# the state: looks.json


def counted_frame(plan: Plan, data: Path, state: dict[str, Any]):
    """The curves.csv rows of exactly the runs the latest look counted (its ``runs`` in looks.json), read
    from where each finished run lies (a source the plan lists, or a look's export), every row's sweep
    set to the plan's name so that each arm is one configuration; None before the first look."""
    if not state["looks"]:
        return None
    counted = state["looks"][-1]["runs"]
    wanted: set[tuple[str, int]] = set()
    for arm in plan.arms:
        runs = arm_runs(plan, arm, data, len(state["looks"]))
        if missing := [s for s in counted.get(arm.name, []) if s not in runs]:
            raise PlanError("(data)", str(data), f"look {len(state['looks'])} counted {arm.name} seeds "
                            f"{seed_ranges(missing)}, which no source holds finished now", plan.path)
        wanted |= {(runs[s].where, s) for s in counted.get(arm.name, [])}
    df = load_sweeps(sorted({str(Path(w).parent) for w, _ in wanted})).frame
    df = df[[(t, int(sd)) in wanted for t, sd in zip(df["trial_dir"], df["seed"])]].copy()
    df["sweep"] = plan.name
    return df
