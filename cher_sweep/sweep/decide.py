"""python -m cher_sweep.decide PLAN.yaml — decide a claim with seeds added in looks.

A plan (``reports/plans/<plan>.yaml``, committed before its first look) names the claim, its checks
(X vs Y with the direction expected, seeds per look, most looks), the measures, α, the seed list, and
per arm the single-configuration spec it runs and the runs that existed before the plan
(``existing:``). Each look trains, for every arm of a still-open check, the plan's next seeds that no
source holds finished yet — ``python -m cher_sweep.run SPEC --seeds … --storage
<storage>/<plan>/look<k>`` (``--resume`` when that folder is there) — exports them with
``analysis.export`` to ``<data>/<plan>/look<k>/``, re-tests the checks (``analysis.sequential``:
O'Brien–Fleming-type spending, Holm with α recycling) and appends the look to
``<data>/<plan>/looks.json``, then writes ``<reports>/<plan>/decision.md``. A session can stop in the
middle of a look: the same command continues it, and a finished trial is never trained again. A look's
arms train one after another, or side by side with ``--arms-at-once`` (``cpu_shares``). The
plan's SHA-256 is recorded before look 1 trains; a plan edited afterwards is refused.

The one module of ``cher_sweep`` that imports ``analysis``: it reads what the sweeps wrote through
``analysis.load`` and tests it with ``analysis.sequential``, and shares ``analysis.looks``' pieces of a
plan (its checks, the outcome's words), which ``analysis.claims`` reads back for the README; training
stays a subprocess.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import subprocess
import sys
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Sequence

import numpy as np

# The plan file, its checks, the outcome's words and the seed ranges are analysis.looks', which reads
# plans back for analysis.claims' README tables: one reader, so the two never disagree.
from analysis import looks as L
from analysis.load import AnalysisError
from analysis.looks import PlanArm, PlanError, PlanFile, plan_state, read_plan, seed_ranges
from analysis.looks import outcome as _outcome
from analysis.looks import history
from analysis.paired_look import paired_look

from ..config import ConfigError, group_id, group_ids
from ..metrics import CPU_TIME_S
from .spec import SpecError, load_spec

# --------------------------------------------------------------------------------------
# the plan: analysis.looks reads and validates the file; its specs are loaded here


@dataclass(frozen=True)
class Arm(PlanArm):
    group_id: str  # the configuration's id (``cher_sweep.config.group_id``): which runs are this arm's
    spec_name: str  # the sweep's folder name under <storage>/<plan>/look<k>/
    spec_sha256: str = ""  # the spec file's bytes, pinned in looks.json with group_id at the plan's first record
    # every id this arm's runs may carry (``config.group_ids``): a run recorded before the constant-λ rule
    # carries the id of its config as written
    ids: tuple[str, ...] = ()

    def pin(self) -> dict[str, str]:
        return {"spec": self.spec, "spec_sha256": self.spec_sha256, "group_id": self.group_id}


@dataclass(frozen=True)
class Plan(PlanFile):
    arms: tuple[Arm, ...]

    def arm(self, name: str) -> Arm:
        return next(a for a in self.arms if a.name == name)


def load_plan(path: str | Path) -> Plan:
    """``analysis.looks.read_plan``, and each arm's spec loaded: a spec of one configuration, one sweep
    name per arm. Every mistake is one ``PlanError`` naming the file and the dotted key."""
    pf = read_plan(path)
    _own_runs(pf)
    arms, spec_names = [], {}
    for a in pf.arms:
        key = f"arms.{a.name}.spec"
        try:
            spec = load_spec(a.spec, scale=pf.scale)
        except (ConfigError, SpecError) as e:
            raise PlanError(key, a.spec, f"not a valid spec: {e}", pf.path) from None
        if spec.search is not None or len(spec.points) != 1:
            raise PlanError(key, a.spec, f"allowed: a spec of one configuration (this one has "
                            f"{'a search' if spec.search else f'{len(spec.points)}'}); write one per arm", pf.path)
        if spec.name in spec_names:
            raise PlanError(key, a.spec, f"its sweep name {spec.name!r} is arm {spec_names[spec.name]}'s too; "
                            "allowed: one sweep name per arm", pf.path)
        spec_names[spec.name] = a.name
        cfg = spec.train_config(spec.points[0], 0)
        arms.append(Arm(a.name, a.spec, a.existing, group_id(cfg), spec.name,
                        hashlib.sha256(Path(a.spec).read_bytes()).hexdigest(), group_ids(cfg)))
    return Plan(**{f.name: getattr(pf, f.name) for f in fields(pf)} | {"arms": tuple(arms)})


def _own_runs(pf: PlanFile) -> None:
    """Refuse runs a plan may not count: an ``existing`` source inside another plan's data (a folder holding
    a looks.json, or below one: that plan's looks, whose seeds it tested), and seeds of its list that a
    plan beside it (the other ``*.yaml`` of its folder) also lists: each plan's fresh seeds are its own,
    so no plan re-tests another's runs, whole or hand-picked."""
    for a in pf.arms:
        for j, src in enumerate(a.existing):
            folder = Path(src.data).resolve()
            if owner := next((p for p in (folder, *folder.parents) if (p / L.LOOKS_FILE).is_file()), None):
                raise PlanError(f"arms.{a.name}.existing[{j}].data", src.data, f"allowed: a sweep's export, not a "
                                f"plan's runs ({owner / L.LOOKS_FILE} records them): a plan counts its own looks "
                                "and sweeps' runs only", pf.path)
    here = Path(pf.path).resolve()
    mine = set(pf.seeds)
    for other in sorted(here.parent.glob("*.yaml")):
        if other.resolve() == here:
            continue
        try:
            theirs = read_plan(other)
        except PlanError:
            continue  # not a plan, or a broken one: its own run says so
        if theirs.name != pf.name and (shared := sorted(mine & set(theirs.seeds))):
            raise PlanError("seeds", seed_ranges(shared), f"allowed: seeds no other plan lists (plan {theirs.name}, "
                            f"{other}, lists these too): a plan's seeds are fresh", pf.path)


# --------------------------------------------------------------------------------------
# the runs: which are finished, and their measures


@dataclass(frozen=True)
class RunValue:
    seed: int
    auc: float
    final: float
    time_s: float  # core seconds (analysis.load.core_s): its CPU time, else wall time
    where: str
    cpu_measured: bool = False  # time_s is its CPU time (runs begun before cpu_time_s have wall time only)
    diverged: bool = False  # it diverged (provenance.json lists it): counted at DIVERGED_VALUE on every measure


# What a diverged run counts as, on AUC and final success alike: the lowest a success rate can be, so it
# ranks last. A diverged trial stops and is never retried; left out, its look would never be complete, and
# counting only the runs that did not diverge would favour the method that diverges (docs/deciding.md).
DIVERGED_VALUE = 0.0


def finished_runs(folder: str | Path, gid: str | tuple[str, ...], tolerant: bool = False) -> dict[int, RunValue]:
    """The runs of configuration ``gid`` (or of any of these ids) in one sweep folder (exported or Tune's) that trained every
    planned epoch, by seed. A missing folder holds none; a folder analysis refuses (an impossible value)
    is a PlanError naming it, unless ``tolerant`` (a Tune folder still being written)."""
    from analysis.load import core_s, diverged_runs, load_sweeps  # noqa: PLC0415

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
        curve = d["test/success_rate"].to_numpy(float)
        out[int(seed)] = RunValue(int(seed), float(curve.mean()), float(curve[-1]), float(core_s(d).max()),
                                  str(trial), cpu)
    return out


def _look_dir(root: Path, plan: Plan, k: int) -> Path:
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
        for seed, r in finished_runs(_look_dir(data, plan, k) / arm.spec_name, arm.ids).items():
            if seed in plan.seeds:
                runs.setdefault(seed, r)
    if storage is not None:
        for seed, r in finished_runs(_look_dir(storage, plan, looks_done + 1) / arm.spec_name, arm.ids,
                                     tolerant=True).items():
            if seed in plan.seeds:
                runs.setdefault(seed, r)
    return runs


def export_look(plan: Plan, arm: Arm, storage: Path, data: Path, k: int) -> Path | None:
    """Export look ``k``'s Tune folder of ``arm`` to ``<data>/<plan>/look<k>/``, keeping the trials an
    earlier part of the look exported there: a session that ends mid-look leaves its finished trials
    exported, and the next one, on a fresh machine, trains the rest into a fresh storage folder."""
    src = _look_dir(storage, plan, k) / arm.spec_name
    if not src.is_dir():
        return None
    from analysis.export import export_sweep  # noqa: PLC0415

    dest, n = export_sweep(src, _look_dir(data, plan, k), merge=True)
    print(f"exported: {src} → {dest} ({n} trials)", file=sys.stderr)
    return dest


# --------------------------------------------------------------------------------------
# the state: looks.json


def state_path(plan: Plan, data: Path) -> Path:
    return data / plan.name / "looks.json"


def read_state(plan: Plan, data: Path) -> dict[str, Any] | None:
    """The plan's looks.json (None before its first record), read by ``analysis.looks.read_looks``, the
    same validating reader as the README's (a record decide could not have written is refused), after
    the plan's hash and the arms pinned at its first record: a spec edited, or resolving to another
    configuration, since then is refused."""
    p = state_path(plan, data)
    if not p.exists():
        return None
    try:
        state = L.read_state(p, f" for {plan.path}")
    except AnalysisError as e:
        raise PlanError("(state)", str(p), f"{e}; move it away", plan.path) from None
    if state["plan_sha256"] != plan.sha256:
        raise PlanError("(file)", plan.path, f"changed since its first look (recorded SHA-256 "
                        f"{state['plan_sha256'][:12]}…, now {plan.sha256[:12]}…, in {p}); a plan is fixed once "
                        f"looked at: restore it, or write a new plan", plan.path)
    pinned = state.get("arms")
    if pinned is not None:  # plans first recorded before arms were pinned have none
        now = {a.name: a.pin() for a in plan.arms}
        if not isinstance(pinned, dict) or set(pinned) != set(now):
            raise PlanError("(state)", str(p), "its arms are not the plan's; move it away", plan.path)
        for name, was in pinned.items():
            for key, what in (("group_id", "resolves to another configuration"), ("spec_sha256", "changed")):
                if not isinstance(was, dict) or was.get(key) != now[name][key]:
                    raise PlanError(f"arms.{name}.spec", now[name]["spec"], f"{what} since the plan's first record "
                                    f"(pinned {key} {str((was or {}).get(key))[:12]}…, now {now[name][key][:12]}…, "
                                    f"in {p}); an arm is fixed once its plan is recorded: restore it, or write a new "
                                    "plan", plan.path)
    try:
        L.read_looks(p, plan)
    except AnalysisError as e:
        raise PlanError("(state)", str(p), f"{e}; move it away", plan.path) from None
    _replay(plan, state, data, p)
    return state


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def _replay(plan: Plan, state: dict[str, Any], data: Path, path: Path) -> None:
    """Each recorded look, tested again from the runs it lists (found where the plan keeps them: its
    sources and its looks' exports): a record that the runs do not give, however consistent in itself (a
    forged "separated"), is refused. The test is deterministic, so decide's own records replay exactly."""
    replayed: dict[str, Any] = {"looks": []}
    for j, look in enumerate(state["looks"]):
        k = j + 1
        _, per_check, _ = targets(plan, replayed)
        runs = {}
        for arm in plan.arms:
            have = arm_runs(plan, arm, data, k)
            if lacking := [s for s in look["runs"].get(arm.name, []) if s not in have]:
                raise PlanError("(state)", str(path), f"looks[{j}] counted {arm.name} seeds {seed_ranges(lacking)}, "
                                "which no source of the plan holds finished; restore the data, or move it away",
                                plan.path)
            runs[arm.name] = {s: have[s] for s in look["runs"].get(arm.name, [])}
        try:
            again = (paired_look(plan, replayed["looks"], k, per_check, runs) if plan.paired
                     else test_look(plan, replayed, k, per_check, runs)["hypotheses"])
        except ConfigError as e:
            raise PlanError("(state)", str(path), f"looks[{j}] cannot be tested again from its runs ({e}); move it "
                            "away", plan.path) from None
        for h, (rec, want) in enumerate(zip(look["hypotheses"], again)):
            if diff := next((key for key in sorted(set(rec) | set(want)) if not _same(rec.get(key), want.get(key))),
                            None):
                raise PlanError("(state)", str(path), f"looks[{j}].hypotheses[{h}].{diff} = {rec.get(diff)!r}, but its "
                                f"runs give {want.get(diff)!r}: not a record decide wrote; move it away", plan.path)
        replayed["looks"].append(look)


def write_state(plan: Plan, data: Path, state: dict[str, Any]) -> None:
    p = state_path(plan, data)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(state, indent=1, allow_nan=False) + "\n")
    tmp.replace(p)  # whole or not at all: a session killed here leaves the previous state


def open_checks(plan: Plan, state: dict[str, Any]) -> list[int]:
    return L.open_checks(plan, state["looks"])


def targets(plan: Plan, state: dict[str, Any]) -> tuple[int, dict[int, int], dict[str, int]]:
    """``analysis.looks.targets`` of the plan's state."""
    return L.targets(plan, state["looks"])


# --------------------------------------------------------------------------------------
# one look's test


def test_look(plan: Plan, state: dict[str, Any], k: int, per_check: dict[int, int],
              runs: dict[str, dict[int, RunValue]]) -> dict[str, Any]:
    """The look's record: every hypothesis re-tested (the open ones with their new runs; α recycled to
    all through Holm), with its stop reason."""
    from analysis import sequential as Q  # noqa: PLC0415
    from analysis import stats  # noqa: PLC0415

    hyps = plan.hypotheses()
    z, t, stop = history(state["looks"], len(hyps))
    prev = state["looks"][-1]["hypotheses"] if state["looks"] else [None] * len(hyps)
    recs: list[dict[str, Any]] = []
    for h, (i, measure) in enumerate(hyps):
        ch = plan.checks[i]
        if i not in per_check or stop[h] != "open":
            recs.append({**(prev[h] or {}), "tested": False})
            continue
        n = per_check[i]
        seeds = plan.seeds[:n]
        xs = np.array([getattr(runs[ch.x][s], measure) for s in seeds if s in runs[ch.x]])
        ys = np.array([getattr(runs[ch.y][s], measure) for s in seeds if s in runs[ch.y]])
        tk = 1.0 if k == ch.max_looks else float(Q.information_fractions(len(xs), len(ys), ch.max_seeds,
                                                                          ch.max_seeds))
        if t[h] and tk <= t[h][-1]:
            raise PlanError("(data)", f"{len(xs)} vs {len(ys)} runs", f"look {k} of {ch.label()} has no more "
                            "finished runs than the look before; see the trials' error.txt", plan.path)
        zk = float(Q.mann_whitney_z(xs, ys))
        p, se = stats.prob_improvement(xs, ys), float(Q.prob_improvement_se(xs, ys)[1])
        z[h].append(zk)
        t[h].append(tk)
        recs.append({"check": i, "x": ch.x, "y": ch.y, "expect": ch.expect, "measure": measure, "tested": True,
                     "look": k, "n_x": len(xs), "n_y": len(ys), "seeds": [s for s in seeds if s in runs[ch.x]
                                                                          and s in runs[ch.y]],
                     "t": tk, "z": zk, "p_improve": p, "se": se,
                     "median_x": float(np.median(xs)), "median_y": float(np.median(ys))})
    H = len(hyps)
    rej = Q.holm_reject_one([np.array(zi) for zi in z], t, plan.alpha)
    adj = Q.holm_adjusted_p(z, t)
    for h, rec in enumerate(recs):
        if not t[h]:
            rec.update({"stop": "open", "rejected": False, "p_adjusted": 1.0})
            continue
        ch = plan.checks[hyps[h][0]]
        # the level in force for h: α over the hypotheses not rejected, counting h itself
        level = plan.alpha / (H - int(rej.sum()) + int(rej[h]))
        rec["p_adjusted"], rec["rejected"] = float(adj[h]), bool(rej[h])
        if rec["tested"]:
            c = float(Q.obf_boundaries(t[h], level)[-1])
            rec["bound"], rec["level"] = c, level
            rec["lo"] = max(0.0, rec["p_improve"] - c * rec["se"])  # the repeated CI at the level in force
            rec["hi"] = min(1.0, rec["p_improve"] + c * rec["se"])
        if rej[h]:
            if stop[h] != "separated":
                rec["stop"], rec["stop_look"] = "separated", k
        elif not rec["tested"]:
            pass  # stopped at an earlier look: its reason stands
        elif bool(Q.large_effect_ruled_out(ch.expect, rec["lo"], rec["hi"])):
            rec["stop"], rec["stop_look"] = "large effect ruled out", k
        elif k >= ch.max_looks:
            rec["stop"], rec["stop_look"] = "last look", k
        else:
            rec["stop"] = "open"
    return {"look": k, "runs": {a: sorted(r) for a, r in runs.items()}, "hypotheses": recs}


# --------------------------------------------------------------------------------------
# decision.md


def decision_markdown(plan: Plan, state: dict[str, Any]) -> str:
    if plan.paired:
        from analysis.paired_look import decision_markdown as paired_markdown  # noqa: PLC0415
        return paired_markdown(plan, state)
    looks = state["looks"]
    hyps = plan.hypotheses()
    path = state.get("plan", plan.path)  # as first given: the file is regenerated byte for byte from looks.json
    lines = [f"# {plan.claim}: {plan.name}", "",
             *([plan.text, ""] if plan.text else []),
             f"Plan `{path}` (SHA-256 `{plan.sha256[:16]}…`), α = {plan.alpha} over {len(hyps)} tests "
             f"({len(plan.checks)} checks × {', '.join(plan.measures)}): two-sided Mann–Whitney z per look against "
             "O'Brien–Fleming-type α-spending boundaries, Holm with α recycling across the tests (Maurer & Bretz "
             "2013); a check stops when separated, when the repeated CI of P(X > Y) rules out a large effect "
             "(0.71) on the side it expects, or at its last look.", "",
             f"Looks done: {len(looks)} of at most {plan.max_looks}.", "",
             "| check | measure | looks | seeds per arm | stop | P(X > Y) [repeated CI] | z / bound | adjusted p "
             "| outcome |", "|---|---|---|---|---|---|---|---|---|"]
    words = []
    last = looks[-1]["hypotheses"] if looks else []
    for h, (i, m) in enumerate(hyps):
        ch = plan.checks[i]
        rec = last[h] if last else {}
        tested = [lk["hypotheses"][h] for lk in looks if lk["hypotheses"][h].get("tested")]
        if not tested:
            lines.append(f"| {ch.label()} | {m} | 0 | — | open | — | — | — | open |")
            continue
        at = tested[-1]
        seeds = at["seeds"]
        srange = f"{at['n_x']} vs {at['n_y']} (seeds {seed_ranges(seeds)})" if seeds else "—"
        bound = f"{at['bound']:.2f}"
        out = _outcome(ch.expect, rec)
        stop = rec["stop"] + (f" at look {rec['stop_look']}" if rec.get("stop_look") else "")
        lines.append(f"| {ch.label()} | {m} | {len(tested)} | {srange} | {stop} | {at['p_improve']:.2f} "
                     f"[{at['lo']:.2f}, {at['hi']:.2f}] | {at['z']:.2f} / {bound} | {rec['p_adjusted']:.3g} "
                     f"| {out} |")
        what = "AUC" if m == "auc" else "final success"
        base = (f"{ch.x} vs {ch.y} on {what} ({at['n_x']} vs {at['n_y']} seeds, {len(tested)} look(s)): "
                f"P({ch.x} > {ch.y}) = {at['p_improve']:.2f}, medians {at['median_x']:.3f} vs {at['median_y']:.3f}")
        if rec["stop"] == "separated":
            better, worse = (ch.x, ch.y) if at["p_improve"] > 0.5 else (ch.y, ch.x)
            words.append(f"- {base}: {better} beats {worse}, separated at look {rec.get('stop_look', '?')} "
                         f"(adjusted p = {rec['p_adjusted']:.3g}); the claim expects {ch.label()}: {out}.")
        elif rec["stop"] == "large effect ruled out":
            words.append(f"- {base}: not separated, and the repeated CI [{at['lo']:.2f}, {at['hi']:.2f}] rules out "
                         f"a large effect: stopped, {out}.")
        elif rec["stop"] == "last look":
            words.append(f"- {base}: not separated by its last look, and a large effect is not ruled out "
                         f"(repeated CI [{at['lo']:.2f}, {at['hi']:.2f}]): these seeds cannot tell.")
        else:
            words.append(f"- {base}: still open (z = {at['z']:.2f} against {bound}); the next look adds seeds.")
    verdict = plan_state(plan, looks).verdict()  # the claims table's verdict, combined by the plan's rule
    if verdict == "open":
        verdict = "open: checks still take seeds"
    lines += ["", *words, "", f"**Verdict: {verdict}.**", ""]
    if looks:
        lines += [f"The runs counted at look {len(looks)}, per arm (median and IQR over seeds): "
                  "[curves.png](curves.png).", ""]
    if any(r["stop"] == "open" for r in last) or not looks:
        lines.append(f"Continue with: `python -m cher_sweep.decide {path}`")
    else:
        lines.append("Every check has stopped: the plan is done.")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------
# the command


def _separate(data: Path, storage: Path, src: str) -> None:
    """Refuse --data and --storage that are one folder or nest: a look's export would then replace, or
    land inside, the Tune folder it copies (caught before anything trains)."""
    d, s = data.resolve(), storage.resolve()
    if d == s or d in s.parents or s in d.parents:
        raise ConfigError("--data", str(data), f"allowed: a folder apart from --storage {storage} (a look is "
                          "trained under --storage and exported to --data)", "command line")


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m cher_sweep.decide", description=__doc__.splitlines()[0],
                                allow_abbrev=False)
    p.add_argument("plan", help="a plan file, e.g. reports/plans/fig3_handreach.yaml")
    p.add_argument("--storage", default="results", help="Tune results root (default ./results); look k of "
                   "plan P trains under <storage>/P/look<k>/")
    p.add_argument("--data", default="reports/data", help="where looks are exported and looks.json kept "
                   "(default reports/data)")
    p.add_argument("--reports", default="reports", help="where <plan>/decision.md goes (default reports)")
    p.add_argument("--dry-run", action="store_true", help="print what the next look would train and its cost")
    p.add_argument("--report-only", action="store_true", help="rewrite <reports>/<plan>/decision.md and its "
                   "figure from looks.json and the data; train and test nothing")
    p.add_argument("--max-looks-now", type=int, default=None, metavar="N", help="stop after N looks this run")
    p.add_argument("--max-concurrent", type=int, default=None, metavar="N", help="passed to cher_sweep.run")
    p.add_argument("--num-cpus", type=int, default=None, metavar="N", help="passed to cher_sweep.run")
    p.add_argument("--arms-at-once", action="store_true", help="train a look's arms side by side, one "
                   "cher_sweep.run each, with --num-cpus (required) split between them")
    return p


def _missing(plan: Plan, per_arm: dict[str, int], runs: dict[str, dict[int, RunValue]]) -> dict[str, list[int]]:
    return {a: [s for s in plan.seeds[:n] if s not in runs[a]] for a, n in per_arm.items()}


def _seeds_arg(seeds: Sequence[int]) -> str:
    """--seeds for cher_sweep.run: a comma list; one seed gets a trailing comma (a bare "7" is a count)."""
    return ",".join(map(str, seeds)) + ("," if len(seeds) == 1 else "")


def _cost(plan: Plan, arm: Arm, seeds: list[int], runs: dict[int, RunValue], data: Path) -> str:
    """Core-hours of ``seeds`` at the mean time of this configuration's finished runs (the plan's, else
    any committed sweep's under ``data`` with the same group_id: the estimate only, never counted), or
    the sweep runner's own estimate when none has finished anywhere. Runs that measured their CPU time
    are averaged alone when there are any: a wall time taken beside other trials overstates the cost."""
    where = "in the plan's sources"
    if not runs:
        where = "in committed sweeps, not counted"
        for d in sorted(data.iterdir()) if data.is_dir() else []:
            if (d / "sweep.json").exists():
                runs = {**runs, **{f"{d.name}/{k}": v for k, v in finished_runs(d, arm.ids, tolerant=True).items()}}
    if runs:
        cpu = [r for r in runs.values() if r.cpu_measured]
        used, what = (cpu, "CPU time") if cpu else (list(runs.values()), "wall time")
        left = f"; {len(runs) - len(cpu)} with wall time only left out" if cpu and len(cpu) < len(runs) else ""
        per = float(np.mean([r.time_s for r in used])) / 3600
        return (f"≈ {per * len(seeds):.2f} core-hours ({per * 60:.1f} core-min a trial: the mean {what} of "
                f"{len(used)} finished run(s) of this configuration, {where}{left})")
    cmd = [sys.executable, "-m", "cher_sweep.run", arm.spec, "--seeds", _seeds_arg(seeds),
           "--dry-run"] + (["--scale", plan.scale] if plan.scale else [])
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    total = [line for line in r.stdout.splitlines() if line.startswith("total:")]
    return (f"{total[0].split(', ≈ ', 1)[-1].strip()}: cher_sweep.run --dry-run's estimate from rates measured now "
            "(no finished run of this configuration yet)") if total else "no estimate (cher_sweep.run --dry-run failed)"


def _command(plan: Plan, arm: Arm, seeds: list[int], k: int, a: argparse.Namespace,
             cpus: int | None, limit: int | None) -> list[str]:
    storage = Path(a.storage) / plan.name / f"look{k}"
    cmd = [sys.executable, "-m", "cher_sweep.run", arm.spec, "--storage", str(storage)]
    if (storage / arm.spec_name / "tuner.pkl").exists():
        cmd.append("--resume")  # the look began in an earlier session: Tune keeps its finished trials
    else:
        cmd += ["--seeds", _seeds_arg(seeds)] + (["--scale", plan.scale] if plan.scale else [])
        cmd += [f"--max-concurrent={limit}"] if limit else []
        exp = storage / arm.spec_name
        if exp.is_dir() and _never_trained(exp) and (exp / "sweep.json").exists():
            # a start stopped before Tune began (a Ctrl-C while Ray started): --resume cannot continue it
            # ("nothing to resume"), and its sweep.json makes it a sweep a new run refuses; nothing trained
            # there (only the lock and sweep.json), so it is started anew
            cmd.append("--overwrite")
    cmd += [f"--num-cpus={cpus}"] if cpus else []
    print(f"look {k}: {arm.name}: seeds {','.join(map(str, seeds))}: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
    return cmd


def _never_trained(exp: Path) -> bool:
    """Whether a sweep folder holds nothing but what cher_sweep.run writes before Tune starts: its lock and
    sweep.json (no Tune state, no trial folder)."""
    return all(p.name in (".driver.lock", "sweep.json") and p.is_file() and not p.is_symlink() for p in exp.iterdir())


def cpu_shares(n: int, cpus: int) -> list[list[int]]:
    """``n`` arms side by side on ``cpus`` CPUs: groups of at most ``cpus`` arms, one after another, and
    each arm's CPUs within its group (the remainder to the first arms)."""
    out = []
    for g in range(0, n, cpus):
        w = min(cpus, n - g)
        out.append([cpus // w + (i < cpus % w) for i in range(w)])
    return out


def _train(plan: Plan, to_train: list[tuple[Arm, list[int]]], k: int, a: argparse.Namespace) -> int:
    """Train the arms' seeds of look ``k``; 2 as soon as a ``cher_sweep.run`` refuses its input, 130 on
    Ctrl-C, else the last exit status. With ``--arms-at-once`` up to ``--num-cpus`` arms train side by side, one
    ``cher_sweep.run`` (and one local Ray) each, the CPUs split between them: one after another, each arm's
    last seeds would leave cores idle while the next arm waits."""
    shares = cpu_shares(len(to_train), a.num_cpus) if a.arms_at_once else [[a.num_cpus]] * len(to_train)
    rc, g = 0, 0
    for cpus in shares:
        group, g = to_train[g:g + len(cpus)], g + len(cpus)
        # side by side, each arm's trial limit is its share of the CPUs (or less, with --max-concurrent)
        limits = [min(c, a.max_concurrent or c) for c in cpus] if a.arms_at_once else [a.max_concurrent] * len(group)
        procs = [subprocess.Popen(_command(plan, arm, seeds, k, a, c, lim))
                 for (arm, seeds), c, lim in zip(group, cpus, limits)]
        try:
            rcs = [p.wait() for p in procs]
        except KeyboardInterrupt:
            for p in procs:  # the same Ctrl-C reached each run, which stops its trials where they resume
                p.wait()
            print(f"\ninterrupted in look {k}; continue with: python -m cher_sweep.decide {plan.path}",
                  file=sys.stderr)
            return 130
        if 2 in rcs:
            return 2
        rc = rcs[-1]
    return rc


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    data, reports = Path(a.data), Path(a.reports)
    try:
        if a.max_looks_now is not None and a.max_looks_now < 1:
            raise ConfigError("--max-looks-now", a.max_looks_now, "allowed: an integer ≥ 1", "command line")
        if a.arms_at_once and (a.num_cpus is None or a.num_cpus < 2):
            raise ConfigError("--num-cpus", a.num_cpus, "allowed with --arms-at-once: an integer ≥ 2, the CPUs "
                              "split between the arms trained side by side", "command line")
        plan = load_plan(a.plan)
        state = read_state(plan, data) or {"plan": plan.path, "plan_sha256": plan.sha256,
                                           "arms": {a.name: a.pin() for a in plan.arms}, "looks": []}
        if not a.report_only and not a.dry_run:
            _separate(data, Path(a.storage), plan.path)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if a.report_only:
        if not state_path(plan, data).exists():
            print(f"error: {state_path(plan, data)}: no looks.json yet, so nothing to report; "
                  f"python -m cher_sweep.decide {plan.path} takes the first look", file=sys.stderr)
            return 2
        try:
            print(f"wrote: {write_reports(plan, data, reports, state)}", file=sys.stderr)
        except (ConfigError, AnalysisError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        return 0
    taken = 0
    while True:
        k, per_check, per_arm = targets(plan, state)
        if not per_check:
            print(f"{plan.name}: every check has stopped after {len(state['looks'])} look(s); "
                  f"{reports / plan.name / 'decision.md'}", file=sys.stderr)
            return 0
        if a.max_looks_now is not None and taken >= a.max_looks_now:
            print(f"{plan.name}: stopped after {taken} look(s) (--max-looks-now); continue with: "
                  f"python -m cher_sweep.decide {plan.path}", file=sys.stderr)
            return 0
        try:
            runs = {arm.name: arm_runs(plan, arm, data, len(state["looks"]), Path(a.storage)) for arm in plan.arms}
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        missing = _missing(plan, per_arm, runs)
        if a.dry_run:
            print(f"{plan.name}: look {k} of at most {plan.max_looks}; open checks: "
                  + "; ".join(f"{plan.checks[i].label()} to {n} {'pairs' if plan.paired else 'seeds per arm'}"
                             for i, n in per_check.items()))
            for arm_name, seeds in missing.items():
                arm = plan.arm(arm_name)
                have = per_arm[arm_name] - len(seeds)
                if seeds:
                    print(f"  {arm_name} ({arm.spec}): {have} finished, train {len(seeds)} seeds ({seed_ranges(seeds)}): "
                          f"{_cost(plan, arm, seeds, runs[arm_name], data)}")
                else:
                    print(f"  {arm_name} ({arm.spec}): all {have} seeds finished, nothing to train")
            return 0
        if not state_path(plan, data).exists():
            _record(plan, data, reports, state)  # the plan's hash, before anything of look 1 trains
        if (rc := _train(plan, [(plan.arm(n), s) for n, s in missing.items() if s], k, a)) in (2, 130):
            return rc
        for arm_name in missing:
            export_look(plan, plan.arm(arm_name), Path(a.storage), data, k)
        try:
            runs = {arm.name: arm_runs(plan, arm, data, len(state["looks"])) for arm in plan.arms}
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        if short := {arm: s for arm, s in _missing(plan, per_arm, runs).items() if s}:
            print(f"error: look {k} is not complete: unfinished seeds "
                  + "; ".join(f"{arm} {','.join(map(str, s))}" for arm, s in short.items())
                  + f"; run python -m cher_sweep.decide {plan.path} again to continue (errored trials are retried)",
                  file=sys.stderr)
            return 1
        try:
            look = ({"look": k, "runs": {a: sorted(r) for a, r in runs.items()},
                     "hypotheses": paired_look(plan, state["looks"], k, per_check, runs)}
                    if plan.paired else test_look(plan, state, k, per_check, runs))
            gone = {a: sorted(s for s, r in rs.items() if r.diverged) for a, rs in runs.items()}
            if gone := {a: s for a, s in gone.items() if s}:
                look["diverged"] = gone  # counted at DIVERGED_VALUE; decision.md names them
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        state["looks"].append(look)
        out = _record(plan, data, reports, state)
        taken += 1
        print(f"{plan.name}: look {k} recorded; {out}", file=sys.stderr)


def counted_frame(plan: Plan, data: Path, state: dict[str, Any]):
    """The curves.csv rows of exactly the runs the latest look counted (its ``runs`` in looks.json), read
    from where each finished run lies (a source the plan lists, or a look's export), every row's sweep
    set to the plan's name so that each arm is one configuration; None before the first look."""
    from analysis.load import load_sweeps  # noqa: PLC0415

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


def write_figure(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> list[Path]:
    """``<reports>/<plan>/curves.png`` (and .pdf): the test success of the runs the latest look counted,
    median and IQR over their seeds per arm, as the paper draws its figures; none before the first look."""
    df = counted_frame(plan, data, state)
    if df is None:
        return []
    from analysis.curves import config_curves  # noqa: PLC0415
    from analysis.plots import plot_curves  # noqa: PLC0415

    k = len(state["looks"])
    return plot_curves(config_curves(df), reports / plan.name / "curves",
                       title=f"{plan.claim}: the runs of {plan.name} at look {k} (median and IQR over seeds)")


def _record(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> Path:
    """looks.json and the decision.md made from it, together, so that a committed state always has its
    words beside it (from the first record, which holds only the plan's hash, on); from look 1 on, the
    figure of the runs counted too."""
    write_state(plan, data, state)
    return write_reports(plan, data, reports, state)


def write_reports(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> Path:
    """``<reports>/<plan>/decision.md`` from ``state`` and, from look 1 on, its figure (``--report-only``
    alone: looks.json is only read)."""
    out = reports / plan.name / "decision.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(decision_markdown(plan, state))
    for f in write_figure(plan, data, reports, state):
        print(f"wrote: {f}", file=sys.stderr)
    return out


if __name__ == "__main__":
    sys.exit(main())
