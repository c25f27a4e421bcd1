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
middle of a look: the same command continues it, and a finished trial is never trained again. The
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
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

# The plan's checks and sources, the outcome's words and the seed ranges are analysis.looks', which reads
# plans back for analysis.claims' README tables: one definition, so the two never disagree.
from analysis.looks import MEASURES, PlanCheck, Source, seed_ranges
from analysis.looks import outcome as _outcome

from ..config import ConfigError
from ..config import _suggest, group_id
from .spec import SpecError, load_spec

EXPECTS = (">", "≈", "≤")
_NAME = re.compile(r"^[a-z0-9][a-z0-9_]*$")


# --------------------------------------------------------------------------------------
# the plan


@dataclass(frozen=True)
class Arm:
    name: str
    spec: str
    group_id: str  # the configuration's id (``cher_sweep.config.group_id``): which runs are this arm's
    spec_name: str  # the sweep's folder name under <storage>/<plan>/look<k>/
    existing: tuple[Source, ...]


@dataclass(frozen=True)
class Plan:
    path: str
    sha256: str
    name: str
    claim: str
    text: str
    alpha: float
    measures: tuple[str, ...]
    combine: str  # analysis.claims.combine's op: "all" | "any"
    scale: str | None
    seeds: tuple[int, ...]
    arms: tuple[Arm, ...]
    checks: tuple[PlanCheck, ...]

    def arm(self, name: str) -> Arm:
        return next(a for a in self.arms if a.name == name)

    @property
    def max_looks(self) -> int:
        return max(c.max_looks for c in self.checks)

    def hypotheses(self) -> list[tuple[int, str]]:
        """(check index, measure) of every test of the family, in order."""
        return [(i, m) for i in range(len(self.checks)) for m in self.measures]


class PlanError(ConfigError):
    pass


def _keys(d: Any, key: str, allowed: Sequence[str], required: Sequence[str], src: str) -> dict:
    if not isinstance(d, dict):
        raise PlanError(key or "(top level)", d, "allowed: a mapping", src)
    for k in d:
        if k not in allowed:
            raise PlanError(f"{key}.{k}" if key else str(k), d[k],
                            f"allowed keys: {', '.join(allowed)}{_suggest(str(k), allowed)}", src)
    for k in required:
        if k not in d:
            raise PlanError(f"{key}.{k}" if key else k, None, "required", src)
    return d


def _int(v: Any, key: str, lo: int, src: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise PlanError(key, v, f"allowed: an integer ≥ {lo}", src)
    return v


def _seed_list(v: Any, key: str, src: str) -> tuple[int, ...]:
    if isinstance(v, dict):
        _keys(v, key, ("start", "count"), ("start", "count"), src)
        start, count = _int(v["start"], f"{key}.start", 0, src), _int(v["count"], f"{key}.count", 1, src)
        return tuple(range(start, start + count))
    if not isinstance(v, list) or not v or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0
                                                   for s in v) or len(set(v)) != len(v):
        raise PlanError(key, v, "allowed: a list of distinct integers ≥ 0, or {start: S, count: N}", src)
    return tuple(v)


def load_plan(path: str | Path) -> Plan:
    """Read and validate a plan file; every mistake is one ``PlanError`` naming the dotted key."""
    import yaml  # noqa: PLC0415

    p = Path(path)
    src = str(path)
    try:
        blob = p.read_bytes()
    except OSError as e:
        raise PlanError("(file)", src, f"cannot read it: {e.strerror}", src) from None
    try:
        raw = yaml.safe_load(blob)
    except yaml.YAMLError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        raise PlanError("(file)", src, f"not valid YAML{f' (line {line + 1})' if line is not None else ''}",
                        src) from None
    top = ("name", "claim", "text", "alpha", "measures", "combine", "scale", "seeds", "arms", "checks")
    _keys(raw, "", top, ("name", "claim", "alpha", "seeds", "arms", "checks"), src)
    name = raw["name"]
    if not isinstance(name, str) or not _NAME.match(name):
        raise PlanError("name", name, "allowed: lower-case letters, digits and _ (it names folders)", src)
    alpha = raw["alpha"]
    if isinstance(alpha, bool) or not isinstance(alpha, (int, float)) or not 0 < alpha <= 0.2:
        raise PlanError("alpha", alpha, "allowed: a number in (0, 0.2]", src)
    measures = raw.get("measures", list(MEASURES))
    if not isinstance(measures, list) or not measures or any(m not in MEASURES for m in measures) \
            or len(set(measures)) != len(measures):
        raise PlanError("measures", measures, f"allowed: a list of distinct {', '.join(MEASURES)}", src)
    combine = raw.get("combine", "all")
    if combine not in ("all", "any"):
        raise PlanError("combine", combine, "allowed: all (every check must hold), any (one, none contradicted)", src)
    scale = raw.get("scale")
    if scale is not None and scale not in ("paper", "laptop", "smoke"):
        raise PlanError("scale", scale, "allowed: paper, laptop, smoke (or leave it out: each spec's own)", src)
    seeds = _seed_list(raw["seeds"], "seeds", src)

    arms_raw = raw["arms"]
    if not isinstance(arms_raw, dict) or not arms_raw:
        raise PlanError("arms", arms_raw, "allowed: a mapping of arm names to {spec, existing}", src)
    arms, spec_names = [], {}
    for an, a in arms_raw.items():
        key = f"arms.{an}"
        if not isinstance(an, str) or not _NAME.match(an):
            raise PlanError(key, an, "allowed: an arm name of lower-case letters, digits and _", src)
        _keys(a, key, ("spec", "existing"), ("spec",), src)
        try:
            spec = load_spec(a["spec"], scale=scale)
        except (ConfigError, SpecError) as e:
            raise PlanError(f"{key}.spec", a["spec"], f"not a valid spec: {e}", src) from None
        if spec.search is not None or len(spec.points) != 1:
            raise PlanError(f"{key}.spec", a["spec"], f"allowed: a spec of one configuration (this one has "
                            f"{'a search' if spec.search else f'{len(spec.points)}'}); write one per arm", src)
        if spec.name in spec_names:
            raise PlanError(f"{key}.spec", a["spec"], f"its sweep name {spec.name!r} is arm "
                            f"{spec_names[spec.name]}'s too; allowed: one sweep name per arm", src)
        spec_names[spec.name] = an
        existing = []
        ex = a.get("existing") or []
        if not isinstance(ex, list):
            raise PlanError(f"{key}.existing", ex, "allowed: a list of {data: FOLDER, seeds: [...]}", src)
        for j, s in enumerate(ex):
            k2 = f"{key}.existing[{j}]"
            _keys(s, k2, ("data", "seeds"), ("data", "seeds"), src)
            if not isinstance(s["data"], str) or not s["data"]:
                raise PlanError(f"{k2}.data", s["data"], "allowed: an exported sweep folder", src)
            ss = _seed_list(s["seeds"], f"{k2}.seeds", src)
            if not set(ss) <= set(seeds):
                raise PlanError(f"{k2}.seeds", list(ss), f"allowed: seeds of the plan's seed list "
                                f"({seeds[0]}…{seeds[-1]})", src)
            existing.append(Source(s["data"], ss))
        arms.append(Arm(an, a["spec"], group_id(spec.train_config(spec.points[0], 0)), spec.name, tuple(existing)))

    checks_raw = raw["checks"]
    if not isinstance(checks_raw, list) or not checks_raw:
        raise PlanError("checks", checks_raw, "allowed: a non-empty list of {x, y, expect, seeds_per_look, "
                        "max_looks}", src)
    checks, names = [], [a.name for a in arms]
    for i, c in enumerate(checks_raw):
        key = f"checks[{i}]"
        _keys(c, key, ("x", "y", "expect", "seeds_per_look", "max_looks"),
              ("x", "y", "expect", "seeds_per_look", "max_looks"), src)
        for side in ("x", "y"):
            if c[side] not in names:
                raise PlanError(f"{key}.{side}", c[side], f"allowed: an arm ({', '.join(names)})"
                                f"{_suggest(str(c[side]), names)}", src)
        if c["x"] == c["y"]:
            raise PlanError(f"{key}.y", c["y"], "allowed: an arm other than x", src)
        if c["expect"] not in EXPECTS:
            raise PlanError(f"{key}.expect", c["expect"], f"allowed: {', '.join(EXPECTS)}", src)
        ch = PlanCheck(c["x"], c["y"], c["expect"], _int(c["seeds_per_look"], f"{key}.seeds_per_look", 2, src),
                       _int(c["max_looks"], f"{key}.max_looks", 1, src))
        if ch.max_seeds > len(seeds):
            raise PlanError(f"{key}.max_looks", ch.max_looks, f"allowed: seeds_per_look × max_looks ≤ the "
                            f"{len(seeds)} seeds of the seed list", src)
        checks.append(ch)
    if len({(c.x, c.y) for c in checks}) != len(checks):
        raise PlanError("checks", [c.label() for c in checks], "allowed: each pair of arms once", src)
    used = {a for c in checks for a in (c.x, c.y)}
    if unused := [a for a in names if a not in used]:
        raise PlanError(f"arms.{unused[0]}", unused[0], "allowed: arms that a check compares", src)
    return Plan(src, hashlib.sha256(blob).hexdigest(), name, str(raw["claim"]), str(raw.get("text", "")),
                float(alpha), tuple(measures), combine, scale, seeds, tuple(arms), tuple(checks))


# --------------------------------------------------------------------------------------
# the runs: which are finished, and their measures


@dataclass(frozen=True)
class RunValue:
    seed: int
    auc: float
    final: float
    time_s: float
    where: str


def finished_runs(folder: str | Path, gid: str) -> dict[int, RunValue]:
    """The runs of configuration ``gid`` in one sweep folder (exported or Tune's) that trained every
    planned epoch, by seed. A missing folder holds none."""
    from analysis.load import AnalysisError, load_sweeps  # noqa: PLC0415

    folder = Path(folder)
    if not folder.is_dir():
        return {}
    try:
        df = load_sweeps([folder]).frame
    except AnalysisError:
        return {}  # nothing readable yet (a sweep that has not written its first epoch)
    if df.empty or "group_id" not in df:
        return {}
    df = df[df["group_id"] == gid]
    out: dict[int, RunValue] = {}
    for (trial, seed), d in df.sort_values("epoch").groupby(["trial_dir", "seed"]):
        planned = int(d["epochs_planned"].iloc[0])
        if int(d["epoch"].max()) < planned or len(d) < planned:
            continue  # stopped short: not finished, so it is trained again
        curve = d["test/success_rate"].to_numpy(float)
        out[int(seed)] = RunValue(int(seed), float(curve.mean()), float(curve[-1]), float(d["time_s"].max()),
                                  str(trial))
    return out


def _look_dir(root: Path, plan: Plan, k: int) -> Path:
    return root / plan.name / f"look{k}"


def arm_runs(plan: Plan, arm: Arm, data: Path, looks_done: int, storage: Path | None = None) -> dict[int, RunValue]:
    """Every finished run of the arm the plan may count: its ``existing`` sources (their listed seeds
    only), the looks exported so far, and (``storage``) the look under way's Tune folder, whose finished
    trials a session may have left unexported."""
    runs: dict[int, RunValue] = {}
    for s in arm.existing:
        for seed, r in finished_runs(s.data, arm.group_id).items():
            if seed in s.seeds:
                runs.setdefault(seed, r)
    for k in range(1, looks_done + 2):  # the looks recorded, and the one under way
        for seed, r in finished_runs(_look_dir(data, plan, k) / arm.spec_name, arm.group_id).items():
            if seed in plan.seeds:
                runs.setdefault(seed, r)
    if storage is not None:
        for seed, r in finished_runs(_look_dir(storage, plan, looks_done + 1) / arm.spec_name, arm.group_id).items():
            if seed in plan.seeds:
                runs.setdefault(seed, r)
    return runs


# --------------------------------------------------------------------------------------
# the state: looks.json


def state_path(plan: Plan, data: Path) -> Path:
    return data / plan.name / "looks.json"


def read_state(plan: Plan, data: Path) -> dict[str, Any] | None:
    p = state_path(plan, data)
    if not p.exists():
        return None
    try:
        state = json.loads(p.read_text())
        if not isinstance(state.get("plan_sha256"), str) or not isinstance(state.get("looks"), list):
            raise ValueError(p)
    except (ValueError, AttributeError):
        raise PlanError("(state)", str(p), "not a looks.json this runner wrote; move it away", plan.path) from None
    if state["plan_sha256"] != plan.sha256:
        raise PlanError("(file)", plan.path, f"changed since its first look (recorded SHA-256 "
                        f"{state['plan_sha256'][:12]}…, now {plan.sha256[:12]}…, in {p}); a plan is fixed once "
                        f"looked at: restore it, or write a new plan", plan.path)
    return state


def write_state(plan: Plan, data: Path, state: dict[str, Any]) -> None:
    p = state_path(plan, data)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(state, indent=1, allow_nan=False) + "\n")
    tmp.replace(p)  # whole or not at all: a session killed here leaves the previous state


def _history(state: dict[str, Any], H: int) -> tuple[list[list[float]], list[list[float]], list[str]]:
    """Per hypothesis: its z's and fractions at the looks it was tested, and its latest stop reason."""
    z: list[list[float]] = [[] for _ in range(H)]
    t: list[list[float]] = [[] for _ in range(H)]
    stop = ["open"] * H
    for look in state["looks"]:
        for h, rec in enumerate(look["hypotheses"]):
            if rec.get("tested"):
                z[h].append(rec["z"])
                t[h].append(rec["t"])
            stop[h] = rec["stop"]
    return z, t, stop


def open_checks(plan: Plan, state: dict[str, Any]) -> list[int]:
    hyps = plan.hypotheses()
    _, _, stop = _history(state, len(hyps))
    return sorted({i for (i, _), s in zip(hyps, stop) if s == "open"})


def targets(plan: Plan, state: dict[str, Any]) -> tuple[int, dict[int, int], dict[str, int]]:
    """The next look k, the cumulative seeds per arm each open check uses at it, and per arm the most
    seeds any of them needs."""
    k = len(state["looks"]) + 1
    per_check = {i: min(k * plan.checks[i].seeds_per_look, plan.checks[i].max_seeds)
                 for i in open_checks(plan, state) if k <= plan.checks[i].max_looks}
    per_arm: dict[str, int] = {}
    for i, n in per_check.items():
        for a in (plan.checks[i].x, plan.checks[i].y):
            per_arm[a] = max(per_arm.get(a, 0), n)
    return k, per_check, per_arm


# --------------------------------------------------------------------------------------
# one look's test


def test_look(plan: Plan, state: dict[str, Any], k: int, per_check: dict[int, int],
              runs: dict[str, dict[int, RunValue]]) -> dict[str, Any]:
    """The look's record: every hypothesis re-tested (the open ones with their new runs; α recycled to
    all through Holm), with its stop reason."""
    from analysis import sequential as Q  # noqa: PLC0415
    from analysis import stats  # noqa: PLC0415

    hyps = plan.hypotheses()
    z, t, stop = _history(state, len(hyps))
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
    outcomes = [_outcome(plan.checks[i].expect, last[h]) for h, (i, _) in enumerate(hyps)] if last else ["open"]
    if "open" in outcomes:
        verdict = "open: checks still take seeds"
    else:
        from analysis.verdicts import combine, truth  # noqa: PLC0415
        verdict = combine(plan.combine, [truth(o) for o in outcomes])
    lines += ["", *words, "", f"**Verdict: {verdict}.**", ""]
    if any(r["stop"] == "open" for r in last) or not looks:
        lines.append(f"Continue with: `python -m cher_sweep.decide {path}`")
    else:
        lines.append("Every check has stopped: the plan is done.")
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------------------
# the command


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
    p.add_argument("--max-looks-now", type=int, default=None, metavar="N", help="stop after N looks this run")
    p.add_argument("--max-concurrent", type=int, default=None, metavar="N", help="passed to cher_sweep.run")
    p.add_argument("--num-cpus", type=int, default=None, metavar="N", help="passed to cher_sweep.run")
    return p


def _missing(plan: Plan, per_arm: dict[str, int], runs: dict[str, dict[int, RunValue]]) -> dict[str, list[int]]:
    return {a: [s for s in plan.seeds[:n] if s not in runs[a]] for a, n in per_arm.items()}


def _seeds_arg(seeds: Sequence[int]) -> str:
    """--seeds for cher_sweep.run: a comma list; one seed gets a trailing comma (a bare "7" is a count)."""
    return ",".join(map(str, seeds)) + ("," if len(seeds) == 1 else "")


def _cost(plan: Plan, arm: Arm, seeds: list[int], runs: dict[int, RunValue], data: Path) -> str:
    """Core-hours of ``seeds`` at the mean time of this configuration's finished runs (the plan's, else
    any committed sweep's under ``data`` with the same group_id: the estimate only, never counted), or
    the sweep runner's own estimate when none has finished anywhere."""
    where = "in the plan's sources"
    if not runs:
        where = "in committed sweeps, not counted"
        for d in sorted(data.iterdir()) if data.is_dir() else []:
            if (d / "sweep.json").exists():
                runs = {**runs, **{f"{d.name}/{k}": v for k, v in finished_runs(d, arm.group_id).items()}}
    if runs:
        per = float(np.mean([r.time_s for r in runs.values()])) / 3600
        return (f"≈ {per * len(seeds):.2f} core-hours ({per * 60:.1f} core-min a trial: the mean of {len(runs)} "
                f"finished run(s) of this configuration, {where})")
    cmd = [sys.executable, "-m", "cher_sweep.run", arm.spec, "--seeds", _seeds_arg(seeds),
           "--dry-run"] + (["--scale", plan.scale] if plan.scale else [])
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    total = [line for line in r.stdout.splitlines() if line.startswith("total:")]
    return (f"{total[0].split(', ≈ ', 1)[-1].strip()}: cher_sweep.run --dry-run's estimate from rates measured now "
            "(no finished run of this configuration yet)") if total else "no estimate (cher_sweep.run --dry-run failed)"


def _train(plan: Plan, arm: Arm, seeds: list[int], k: int, a: argparse.Namespace) -> int:
    storage = Path(a.storage) / plan.name / f"look{k}"
    cmd = [sys.executable, "-m", "cher_sweep.run", arm.spec, "--storage", str(storage)]
    if (storage / arm.spec_name).exists():
        cmd.append("--resume")  # the look began in an earlier session: Tune keeps its finished trials
    else:
        cmd += ["--seeds", _seeds_arg(seeds)] + (["--scale", plan.scale] if plan.scale else [])
        cmd += [f"--max-concurrent={a.max_concurrent}"] if a.max_concurrent else []
    cmd += [f"--num-cpus={a.num_cpus}"] if a.num_cpus else []
    print(f"look {k}: {arm.name}: seeds {','.join(map(str, seeds))}: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
    return subprocess.run(cmd, check=False).returncode


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    data, reports = Path(a.data), Path(a.reports)
    try:
        if a.max_looks_now is not None and a.max_looks_now < 1:
            raise ConfigError("--max-looks-now", a.max_looks_now, "allowed: an integer ≥ 1", "command line")
        plan = load_plan(a.plan)
        state = read_state(plan, data) or {"plan": plan.path, "plan_sha256": plan.sha256, "looks": []}
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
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
        runs = {arm.name: arm_runs(plan, arm, data, len(state["looks"]), Path(a.storage)) for arm in plan.arms}
        missing = _missing(plan, per_arm, runs)
        if a.dry_run:
            print(f"{plan.name}: look {k} of at most {plan.max_looks}; open checks: "
                  + "; ".join(f"{plan.checks[i].label()} to {n} seeds per arm" for i, n in per_check.items()))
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
        for arm_name, seeds in missing.items():
            arm = plan.arm(arm_name)
            if seeds:
                rc = _train(plan, arm, seeds, k, a)
                if rc == 2:
                    return 2
            look_src = Path(a.storage) / plan.name / f"look{k}" / arm.spec_name
            if look_src.is_dir():
                from analysis.export import export_sweep  # noqa: PLC0415
                dest, n = export_sweep(look_src, _look_dir(data, plan, k))
                print(f"exported: {look_src} → {dest} ({n} trials)", file=sys.stderr)
        runs = {arm.name: arm_runs(plan, arm, data, len(state["looks"])) for arm in plan.arms}
        if short := {arm: s for arm, s in _missing(plan, per_arm, runs).items() if s}:
            print(f"error: look {k} is not complete: unfinished seeds "
                  + "; ".join(f"{arm} {','.join(map(str, s))}" for arm, s in short.items())
                  + f"; run python -m cher_sweep.decide {plan.path} again to continue (errored trials are retried)",
                  file=sys.stderr)
            return 1
        try:
            look = test_look(plan, state, k, per_check, runs)
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        state["looks"].append(look)
        out = _record(plan, data, reports, state)
        taken += 1
        print(f"{plan.name}: look {k} recorded; {out}", file=sys.stderr)


def _record(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> Path:
    """looks.json and the decision.md made from it, together, so that a committed state always has its
    words beside it (from the first record, which holds only the plan's hash, on)."""
    write_state(plan, data, state)
    out = reports / plan.name / "decision.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(decision_markdown(plan, state))
    return out


if __name__ == "__main__":
    sys.exit(main())
