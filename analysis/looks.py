"""The plans of ``python -m cher_sweep.decide``, read back: each plan file and its ``looks.json``, checked.

A plan (``reports/plans/<plan>.yaml``) decides a claim with seeds added in looks; the runner records
each look in ``<data>/<plan>/looks.json`` (the plan's SHA-256, per look the runs and one record per
check × measure: its statistics and stop reason). This module reads both without the runner (analysis
reads only ``cher_sweep``'s contract), refuses a ``looks.json`` the runner could not have written for
that plan, and summarises each check at its latest look: looks taken, seeds per arm, the stop reason,
P(X > Y) with its repeated CI and the adjusted p. ``analysis.claims`` renders the summaries into
``reports/README.md``; ``cher_sweep.decide`` words each check's outcome with ``outcome`` here, so the
two never disagree.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from cher_sweep.config import ConfigError, _suggest

from .load import AnalysisError
from .verdicts import combine, truth

STOPS = ("open", "separated", "large effect ruled out", "last look")
MEASURES = ("auc", "final")
LOOKS_FILE = "looks.json"


def seed_ranges(seeds: Sequence[int]) -> str:
    """[0, 1, 2, 5, 7, 8] → "0–2, 5, 7–8"."""
    out, run = [], []
    for s in sorted(seeds):
        if run and s != run[-1] + 1:
            out.append(f"{run[0]}–{run[-1]}" if len(run) > 1 else str(run[0]))
            run = []
        run.append(s)
    if run:
        out.append(f"{run[0]}–{run[-1]}" if len(run) > 1 else str(run[0]))
    return ", ".join(out)


def outcome(expect: str, rec: dict[str, Any]) -> str:
    """A hypothesis record's outcome in ``analysis.claims.outcome``'s words, from the sequential test
    (its stop reason and the side P(X > Y) is on); "open" while it still takes seeds."""
    better = rec.get("p_improve", 0.5) > 0.5
    if rec["stop"] == "separated":
        if expect == "≈":
            return "not supported"
        return ("supported" if better else "contradicted") if expect == ">" else (
            "contradicted" if better else "supported")
    if rec["stop"] == "large effect ruled out":
        # claims' words for the same CI: a ">" that cannot be a large gain is "no large gain"
        return "no large gain" if expect == ">" else "supported"
    return "cannot tell" if rec["stop"] == "last look" else "open"


# --------------------------------------------------------------------------------------
# the plan file


@dataclass(frozen=True)
class Source:
    """Runs of an arm that existed before the plan (``existing:``): an exported folder and the seeds it counts."""

    data: str
    seeds: tuple[int, ...]


@dataclass(frozen=True)
class PlanArm:
    name: str
    spec: str
    existing: tuple[Source, ...]


@dataclass(frozen=True)
class PlanCheck:
    """One check of a plan: X against Y in the direction expected, in looks of seeds_per_look seeds per arm."""

    x: str
    y: str
    expect: str  # ">", "≈" or "≤"
    seeds_per_look: int
    max_looks: int

    @property
    def max_seeds(self) -> int:
        return self.seeds_per_look * self.max_looks

    def label(self) -> str:
        return f"{self.x} {self.expect} {self.y}"

    def design(self) -> str:
        """"looks of 20, up to 100 per arm"; "one look of 5" (a fixed design)."""
        if self.max_looks == 1:
            return f"one look of {self.seeds_per_look}"
        return f"looks of {self.seeds_per_look}, up to {self.max_seeds} per arm"


@dataclass(frozen=True)
class PlanFile:
    """A plan file, validated (``read_plan``); ``cher_sweep.decide.Plan`` adds what its specs say."""

    path: str  # as given: it is recorded in looks.json and decision.md
    sha256: str
    name: str
    claim: str
    text: str
    alpha: float
    measures: tuple[str, ...]
    combine: str  # analysis.verdicts.combine's op: "all" | "any"
    scale: str | None  # None: each spec's own
    seeds: tuple[int, ...]
    arms: tuple[PlanArm, ...]
    checks: tuple[PlanCheck, ...]

    @property
    def max_looks(self) -> int:
        return max(c.max_looks for c in self.checks)

    def hypotheses(self) -> list[tuple[int, str]]:
        """(check index, measure) of every test of the family, in the runner's order."""
        return [(i, m) for i in range(len(self.checks)) for m in self.measures]

    def first_look(self) -> dict[str, tuple[int, ...]]:
        """Per arm, the seeds look 1 needs (the first seeds_per_look of the seed list, the most any of
        its checks takes), in the plan's arm order."""
        n: dict[str, int] = {}
        for c in self.checks:
            for a in (c.x, c.y):
                n[a] = max(n.get(a, 0), c.seeds_per_look)
        return {a.name: self.seeds[:n[a.name]] for a in self.arms if a.name in n}


EXPECTS = (">", "≈", "≤")
SCALES = ("paper", "laptop", "smoke")
_NAME = re.compile(r"^[a-z0-9][a-z0-9_]*$")


class PlanError(AnalysisError, ConfigError):
    """A mistake in a plan file: one line naming the file and the dotted key (``ConfigError``'s form), so
    ``cher_sweep.decide`` reports it as a configuration error and ``analysis``' CLIs as an input error."""


def _is_int(v: Any, lo: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= lo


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
    if not _is_int(v, lo):
        raise PlanError(key, v, f"allowed: an integer ≥ {lo}", src)
    return v


def _seed_list(v: Any, key: str, src: str) -> tuple[int, ...]:
    if isinstance(v, dict):
        _keys(v, key, ("start", "count"), ("start", "count"), src)
        start, count = _int(v["start"], f"{key}.start", 0, src), _int(v["count"], f"{key}.count", 1, src)
        return tuple(range(start, start + count))
    if not isinstance(v, list) or not v or not all(_is_int(s, 0) for s in v) or len(set(v)) != len(v):
        raise PlanError(key, v, "allowed: a list of distinct integers ≥ 0, or {start: S, count: N}", src)
    return tuple(v)


def read_plan(path: str | Path) -> PlanFile:
    """Read and validate a plan file: everything but its specs, which ``cher_sweep.decide.load_plan``
    loads on top (one configuration per arm, one sweep name per arm). Every mistake is one ``PlanError``
    naming the file and the dotted key."""
    import yaml  # noqa: PLC0415

    src = str(path)
    try:
        blob = Path(path).read_bytes()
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
    combine_op = raw.get("combine", "all")
    if combine_op not in ("all", "any"):
        raise PlanError("combine", combine_op, "allowed: all (every check must hold), any (one, none contradicted)",
                        src)
    scale = raw.get("scale")
    if scale is not None and scale not in SCALES:
        raise PlanError("scale", scale, f"allowed: {', '.join(SCALES)} (or leave it out: each spec's own)", src)
    seeds = _seed_list(raw["seeds"], "seeds", src)

    arms_raw = raw["arms"]
    if not isinstance(arms_raw, dict) or not arms_raw:
        raise PlanError("arms", arms_raw, "allowed: a mapping of arm names to {spec, existing}", src)
    arms = []
    for an, a in arms_raw.items():
        key = f"arms.{an}"
        if not isinstance(an, str) or not _NAME.match(an):
            raise PlanError(key, an, "allowed: an arm name of lower-case letters, digits and _", src)
        _keys(a, key, ("spec", "existing"), ("spec",), src)
        if not isinstance(a["spec"], str) or not a["spec"]:
            raise PlanError(f"{key}.spec", a["spec"], "allowed: a spec file", src)
        ex = a.get("existing") or []
        if not isinstance(ex, list):
            raise PlanError(f"{key}.existing", ex, "allowed: a list of {data: FOLDER, seeds: [...]}", src)
        existing = []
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
        arms.append(PlanArm(an, a["spec"], tuple(existing)))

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
    return PlanFile(src, hashlib.sha256(blob).hexdigest(), name, str(raw["claim"]), str(raw.get("text", "")),
                    float(alpha), tuple(measures), combine_op, scale, seeds, tuple(arms), tuple(checks))


# --------------------------------------------------------------------------------------
# looks.json


def _unit(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and 0 <= v <= 1


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_record(plan: PlanFile, k: int, h: int, rec: Any) -> str | None:
    """Why hypothesis h's record at look k is not one the runner writes for this plan (None: it is)."""
    if not isinstance(rec, dict):
        return "not a mapping"
    if rec.get("stop") not in STOPS:
        return f"stop = {rec.get('stop')!r}; allowed: {', '.join(STOPS)}"
    if not isinstance(rec.get("tested"), bool) or not isinstance(rec.get("rejected"), bool):
        return "tested and rejected must be true or false"
    if not _unit(rec.get("p_adjusted")):
        return f"p_adjusted = {rec.get('p_adjusted')!r}; allowed: a number in [0, 1]"
    if rec["rejected"] and rec["stop"] != "separated":
        return f"rejected, yet stop = {rec['stop']!r} (a rejected hypothesis is separated)"
    if "n_x" not in rec:  # never tested yet (its check had no seeds at this look)
        return "tested, yet no statistics" if rec["tested"] or rec["stop"] != "open" else None
    i, measure = plan.hypotheses()[h]
    ch = plan.checks[i]
    want = {"check": i, "x": ch.x, "y": ch.y, "expect": ch.expect, "measure": measure}
    if diff := [f"{key} = {rec.get(key)!r} (the plan's: {v!r})" for key, v in want.items() if rec.get(key) != v]:
        return "; ".join(diff)
    for key in ("p_improve", "lo", "hi"):
        if not _unit(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a number in [0, 1]"
    if not rec["lo"] <= rec["p_improve"] <= rec["hi"]:
        return f"the CI [{rec['lo']}, {rec['hi']}] does not hold P(X > Y) = {rec['p_improve']}"
    for key in ("z", "t", "bound", "se", "median_x", "median_y"):
        if not _number(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a finite number"
    if not 0 < rec["t"] <= 1 or rec["bound"] <= 0 or rec["se"] <= 0:
        return f"t = {rec['t']}, bound = {rec['bound']}, se = {rec['se']}; allowed: t in (0, 1], bound > 0, se > 0"
    for key in ("n_x", "n_y"):
        if not _is_int(rec.get(key), 1) or rec[key] > ch.max_seeds:
            return f"{key} = {rec.get(key)!r}; allowed: 1 to the check's {ch.max_seeds} seeds"
    if not _is_int(rec.get("look"), 1) or rec["look"] > k or (rec["tested"] and rec["look"] != k):
        return f"look = {rec.get('look')!r} in look {k}"
    if "stop_look" in rec and (not _is_int(rec["stop_look"], 1) or rec["stop_look"] > k):
        return f"stop_look = {rec['stop_look']!r} in look {k}"
    seeds = rec.get("seeds")
    if not isinstance(seeds, list) or not all(s in plan.seeds for s in seeds) or len(set(seeds)) != len(seeds):
        return "seeds: allowed: distinct seeds of the plan's seed list"
    return None


def _not_decides(path: Path, why: str, for_plan: str = "") -> AnalysisError:
    """The one line for a looks.json that cher_sweep.decide did not write (``for_plan``: " for PLAN")."""
    return AnalysisError(f"{path}: not a looks.json cher_sweep.decide wrote{for_plan}: {why}")


def read_state(path: str | Path, for_plan: str = "") -> dict[str, Any]:
    """A looks.json, checked for its shape: plan, plan_sha256 and looks numbered 1, 2, …; one
    ``AnalysisError`` naming the file (and ``for_plan``, the plan it should be for) otherwise."""
    path = Path(path)
    try:
        state = json.loads(path.read_text())
    except OSError as e:
        raise AnalysisError(f"{path}: cannot read it: {e.strerror}") from None
    except ValueError as e:
        raise _not_decides(path, f"not JSON ({e})") from None
    if not isinstance(state, dict) or not isinstance(state.get("looks"), list) \
            or not isinstance(state.get("plan_sha256"), str) or not isinstance(state.get("plan"), str):
        raise _not_decides(path, "it needs plan, plan_sha256 and a list of looks", for_plan)
    for j, look in enumerate(state["looks"]):
        if not isinstance(look, dict) or look.get("look") != j + 1:
            got = look.get("look") if isinstance(look, dict) else look
            raise _not_decides(path, f"looks[{j}]: look = {got!r}; allowed: {j + 1}", for_plan)
    return state


def read_looks(path: str | Path, plan: PlanFile) -> list[dict[str, Any]]:
    """The looks of ``plan`` recorded in ``path``; one ``AnalysisError`` naming the file for a file the
    runner did not write for this plan, or for impossible values (a p or a CI end outside [0, 1])."""
    path, for_plan = Path(path), f" for {plan.path}"
    state = read_state(path, for_plan)
    if state["plan_sha256"] != plan.sha256:
        raise AnalysisError(f"{path}: recorded for plan SHA-256 {state['plan_sha256'][:12]}…, but {plan.path} is now "
                            f"{plan.sha256[:12]}…: the plan changed after its first look")
    arms = {a.name for a in plan.arms}
    H = len(plan.hypotheses())
    for j, look in enumerate(state["looks"]):
        k = j + 1
        runs = look.get("runs")
        if not isinstance(runs, dict) or not set(runs) <= arms or not all(
                isinstance(v, list) and all(s in plan.seeds for s in v) for v in runs.values()):
            raise _not_decides(path, f"looks[{j}].runs: allowed: per arm of the plan, seeds of its seed list", for_plan)
        hyps = look.get("hypotheses")
        if not isinstance(hyps, list) or len(hyps) != H:
            raise _not_decides(path, f"looks[{j}].hypotheses: allowed: one record per check × measure ({H})", for_plan)
        for h, rec in enumerate(hyps):
            if why := _check_record(plan, k, h, rec):
                raise _not_decides(path, f"looks[{j}].hypotheses[{h}]: {why}", for_plan)
    return state["looks"]


# --------------------------------------------------------------------------------------
# each check at its latest look


@dataclass(frozen=True)
class CheckState:
    """One check × measure of a plan after its latest look (``looks`` = 0: not tested yet)."""

    check: PlanCheck
    measure: str
    looks: int  # looks at which it was tested
    stop: str  # one of STOPS
    stop_look: int | None
    outcome: str  # ``outcome``'s words
    n_x: int = 0
    n_y: int = 0
    seeds: tuple[int, ...] = ()
    p_improve: float = math.nan
    lo: float = math.nan  # the repeated CI at the level in force when it was last tested
    hi: float = math.nan
    p_adjusted: float = math.nan  # at the latest look (α recycled from the others since)


@dataclass(frozen=True)
class PlanState:
    plan: PlanFile
    looks: int
    checks: tuple[CheckState, ...]

    @property
    def open(self) -> bool:
        return not self.looks or any(c.stop == "open" for c in self.checks)

    def verdict(self) -> str:
        """``analysis.claims.combine`` of the checks' outcomes by the plan's ``combine``, as decision.md
        words it; "open" while a check takes seeds."""

        outs = [c.outcome for c in self.checks]
        if not self.looks or "open" in outs:
            return "open"
        return combine(self.plan.combine, [truth(o) for o in outs])


def plan_state(plan: PlanFile, looks: Sequence[dict[str, Any]]) -> PlanState:
    out = []
    for h, (i, m) in enumerate(plan.hypotheses()):
        ch = plan.checks[i]
        tested = [lk["hypotheses"][h] for lk in looks if lk["hypotheses"][h]["tested"]]
        if not tested:
            out.append(CheckState(ch, m, 0, "open", None, "open"))
            continue
        at, now = tested[-1], looks[-1]["hypotheses"][h]
        out.append(CheckState(ch, m, len(tested), now["stop"], now.get("stop_look"), outcome(ch.expect, now),
                              at["n_x"], at["n_y"], tuple(at["seeds"]), at["p_improve"], at["lo"], at["hi"],
                              now["p_adjusted"]))
    return PlanState(plan, len(looks), tuple(out))


def load_plans(plans_dir: str | Path, data: Sequence[str | Path]) -> list[PlanState]:
    """Every plan in ``plans_dir`` (``*.yaml``) with its looks: ``<D>/<plan name>/looks.json`` for the
    first data folder D that holds one (none: no look yet). A ``looks.json`` under D whose plan is not in
    ``plans_dir`` is an error: its claim could not be shown."""
    plans = [read_plan(p) for p in sorted(Path(plans_dir).glob("*.yaml"))]
    names = {p.name for p in plans}
    for d in map(Path, data):
        for f in sorted(d.glob(f"*/{LOOKS_FILE}")):
            if f.parent.name not in names:
                raise AnalysisError(f"{f}: no plan named {f.parent.name!r} in {plans_dir}")
    out = []
    for plan in plans:
        found = [Path(d) / plan.name / LOOKS_FILE for d in data if (Path(d) / plan.name / LOOKS_FILE).is_file()]
        out.append(plan_state(plan, read_looks(found[0], plan) if found else []))
    return out
