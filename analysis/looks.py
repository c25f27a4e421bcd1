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

from cher_sweep.config import MAX_SEED, ConfigError, YAMLTooBig, _suggest, load_yaml

from .load import AnalysisError
from .verdicts import Rule, combine, evaluate, rule_checks, said, truth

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
    (its stop reason and the side P(X > Y) is on); "open" while it still takes seeds. A paired record
    (``diff``: the median X − Y) reads by ``paired_outcome``."""
    if "diff" in rec:
        return paired_outcome(expect, rec)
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


def paired_outcome(expect: str, rec: dict[str, Any]) -> str:
    """A paired record's outcome (the plan's words: ``reports/plans/handreach_ablations.yaml``).
    ">": supported / contradicted when separated with X / Y better; "≠": supported when separated;
    "≤": supported when its margin test rejected on the low side (X − Y under the margin), contradicted
    when the repeated CI of X − Y lies above 0 ("x better") or its margin test rejected on the high side;
    otherwise "cannot tell" at the last look, "open" before it."""
    if rec["stop"] == "separated":
        if expect == "≠":
            return "supported"
        # the side is the test's own (z > 0: X beats Y; a "≤" check's z is of X − Y − margin)
        if expect == ">":
            return "supported" if rec["z"] > 0 else "contradicted"
        return "supported" if rec["z"] < 0 else "contradicted"
    if rec["stop"] == "x better":
        return "contradicted"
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
    expect: str  # ">", "≈" or "≤"; a paired plan's: ">", "≤" or "≠"
    seeds_per_look: int  # a paired plan's pairs_per_look
    max_looks: int
    name: str = ""  # a paired plan's name of the check (its key under checks:)
    margin: tuple[tuple[str, float], ...] = ()  # a paired "≤" check's margin per measure, in success-rate units

    def margin_of(self, measure: str) -> float:
        return dict(self.margin)[measure]

    @property
    def max_seeds(self) -> int:
        return self.seeds_per_look * self.max_looks

    def label(self) -> str:
        return f"{self.x} {self.expect} {self.y}"

    def design(self) -> str:
        """"looks of 20, up to 100 per arm"; "one look of 5" (a fixed design); paired: "looks of 5 pairs,
        up to 15", with a "≤" check's margin."""
        unit = " pairs" if self.name else ""
        if self.max_looks == 1:
            out = f"one look of {self.seeds_per_look}{unit}"
        else:
            out = f"looks of {self.seeds_per_look}{unit}, up to {self.max_seeds}{' per arm' if not unit else ''}"
        if self.margin:
            out += ", margin " + ", ".join(f"{m} {v:g}" for m, v in self.margin)
        return out


@dataclass(frozen=True)
class PlanClaim:
    """One claim a plan decides: the paper's figure, its statement, and how its checks combine (a rule
    over indices of ``PlanFile.checks``). An unpaired plan decides one claim, by ``combine``."""

    figure: str
    text: str
    rule: Rule


@dataclass(frozen=True)
class PlanFile:
    """A plan file, validated (``read_plan``); ``cher_sweep.decide.Plan`` adds what its specs say.

    Two formats. Unpaired (``claim:``, a list of checks): one claim, one Holm family of every check ×
    measure, Mann–Whitney per look. Paired (``pairing: seed``, ``claims:``, checks by name): each claim is
    a Holm family of its checks × measures, tested on complete seed pairs (Wilcoxon signed-rank per look);
    a check two claims name is one test, recorded once per family."""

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
    pairing: str = "none"  # "seed": a paired plan
    claims: tuple[PlanClaim, ...] = ()  # a paired plan's; an unpaired plan's one claim is ``claim``

    @property
    def paired(self) -> bool:
        return self.pairing == "seed"

    @property
    def max_looks(self) -> int:
        return max(c.max_looks for c in self.checks)

    def the_claims(self) -> tuple[PlanClaim, ...]:
        """The claims the plan decides: a paired plan's ``claims:``; an unpaired plan's one claim."""
        if self.claims:
            return self.claims
        return (PlanClaim(self.claim, self.text, Rule(self.combine, tuple(range(len(self.checks))))),)

    def hypotheses(self) -> list[tuple[int, str]]:
        """(check index, measure) of every test, in the runner's order: family by family (``families``),
        each family's checks in the order its rule names them, each on every measure."""
        return [(i, m) for f in self.the_claims() for i in rule_checks(f.rule) for m in self.measures]

    def families(self) -> list[int]:
        """Per hypothesis (``hypotheses``' order), the index of its claim: its Holm family."""
        return [j for j, f in enumerate(self.the_claims()) for _ in rule_checks(f.rule) for _ in self.measures]

    def first_look(self) -> dict[str, tuple[int, ...]]:
        """Per arm, the seeds look 1 needs (the first seeds_per_look of the seed list, the most any of
        its checks takes), in the plan's arm order."""
        n: dict[str, int] = {}
        for c in self.checks:
            for a in (c.x, c.y):
                n[a] = max(n.get(a, 0), c.seeds_per_look)
        return {a.name: self.seeds[:n[a.name]] for a in self.arms if a.name in n}


EXPECTS = (">", "≈", "≤")
PAIRED_EXPECTS = (">", "≤", "≠")
PAIRED_STOPS = ("open", "separated", "x better", "last look")
PAIRINGS = ("seed", "none")
# A plan is a page of YAML with at most a few hundred seeds: these bound what reading one may cost.
MAX_PLAN_BYTES = 256 * 1024
MAX_PLAN_SEEDS = 10_000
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
    """A seed list, bounded as cher_sweep.run's (at most MAX_PLAN_SEEDS seeds, each ≤ 2**32 − 1): a plan
    whose seeds no run would take is refused before its hash is recorded."""
    if isinstance(v, dict):
        _keys(v, key, ("start", "count"), ("start", "count"), src)
        start, count = _int(v["start"], f"{key}.start", 0, src), _int(v["count"], f"{key}.count", 1, src)
        if count > MAX_PLAN_SEEDS:
            raise PlanError(f"{key}.count", count, f"allowed: at most {MAX_PLAN_SEEDS:,} seeds", src)
        if start + count - 1 > MAX_SEED:
            raise PlanError(f"{key}.start", start, f"allowed: seeds ≤ 2**32 − 1 (start + count − 1 ≤ {MAX_SEED})", src)
        return tuple(range(start, start + count))
    if not isinstance(v, list) or not v or len(v) > MAX_PLAN_SEEDS or not all(_is_int(s, 0) and s <= MAX_SEED
                                                                            for s in v) or len(set(v)) != len(v):
        raise PlanError(key, v, f"allowed: a list of at most {MAX_PLAN_SEEDS:,} distinct integers in [0, 2**32 − 1], "
                        "or {start: S, count: N}", src)
    return tuple(v)


def read_plan(path: str | Path) -> PlanFile:
    """Read and validate a plan file: everything but its specs, which ``cher_sweep.decide.load_plan``
    loads on top (one configuration per arm, one sweep name per arm). Bounded like a spec (bytes, YAML
    values and depth, seed count and range). Every mistake is one ``PlanError`` naming the file and the
    dotted key."""
    import yaml  # noqa: PLC0415

    src = str(path)
    try:
        with open(path, "rb") as f:
            blob = f.read(MAX_PLAN_BYTES + 1)
    except OSError as e:
        raise PlanError("(file)", src, f"cannot read it: {e.strerror}", src) from None
    if len(blob) > MAX_PLAN_BYTES:
        raise PlanError("(file)", src, f"allowed: a plan file of at most {MAX_PLAN_BYTES:,} bytes", src)
    try:
        raw = load_yaml(blob.decode("utf-8"))
    except UnicodeDecodeError:
        raise PlanError("(file)", src, "not UTF-8 text", src) from None
    except YAMLTooBig as e:
        raise PlanError("(file)", src, str(e), src) from None
    except yaml.YAMLError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        raise PlanError("(file)", src, f"not valid YAML{f' (line {line + 1})' if line is not None else ''}",
                        src) from None
    sha = hashlib.sha256(blob).hexdigest()
    if isinstance(raw, dict) and "claims" in raw:
        return _read_paired(raw, src, sha)
    top = ("name", "claim", "text", "alpha", "measures", "combine", "scale", "seeds", "arms", "checks")
    _keys(raw, "", top, ("name", "claim", "alpha", "seeds", "arms", "checks"), src)
    name, alpha, measures, scale, seeds, arms = _common(raw, src)
    combine_op = raw.get("combine", "all")
    if combine_op not in ("all", "any"):
        raise PlanError("combine", combine_op, "allowed: all (every check must hold), any (one, none contradicted)",
                        src)
    checks_raw = raw["checks"]
    if not isinstance(checks_raw, list) or not checks_raw:
        raise PlanError("checks", checks_raw, "allowed: a non-empty list of {x, y, expect, seeds_per_look, "
                        "max_looks}", src)
    names = [a.name for a in arms]
    checks = []
    for i, c in enumerate(checks_raw):
        key = f"checks[{i}]"
        _keys(c, key, ("x", "y", "expect", "seeds_per_look", "max_looks"),
              ("x", "y", "expect", "seeds_per_look", "max_looks"), src)
        _sides(c, key, names, src)
        if c["expect"] not in EXPECTS:
            raise PlanError(f"{key}.expect", c["expect"], f"allowed: {', '.join(EXPECTS)}", src)
        checks.append(_sized(PlanCheck(c["x"], c["y"], c["expect"],
                                       _int(c["seeds_per_look"], f"{key}.seeds_per_look", 2, src),
                                       _int(c["max_looks"], f"{key}.max_looks", 1, src)), key, seeds, src))
    _every_arm_used(checks, names, src)
    return PlanFile(src, sha, name, str(raw["claim"]), str(raw.get("text", "")), float(alpha), tuple(measures),
                    combine_op, scale, seeds, tuple(arms), tuple(checks))


def _common(raw: dict, src: str) -> tuple[str, float, tuple[str, ...], str | None, tuple[int, ...], list[PlanArm]]:
    """What both formats share: name, alpha, measures, scale, seeds and arms."""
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
    return name, float(alpha), tuple(measures), scale, seeds, arms


def _sides(c: dict, key: str, names: list[str], src: str) -> None:
    for side in ("x", "y"):
        if c[side] not in names:
            raise PlanError(f"{key}.{side}", c[side], f"allowed: an arm ({', '.join(names)})"
                            f"{_suggest(str(c[side]), names)}", src)
    if c["x"] == c["y"]:
        raise PlanError(f"{key}.y", c["y"], "allowed: an arm other than x", src)


def _sized(ch: PlanCheck, key: str, seeds: tuple[int, ...], src: str) -> PlanCheck:
    if ch.max_seeds > len(seeds):
        raise PlanError(f"{key}.max_looks", ch.max_looks, f"allowed: seeds_per_look × max_looks ≤ the "
                        f"{len(seeds)} seeds of the seed list", src)
    return ch


def _every_arm_used(checks: Sequence[PlanCheck], names: list[str], src: str) -> None:
    if len({(c.x, c.y) for c in checks}) != len(checks):
        raise PlanError("checks", [c.label() for c in checks], "allowed: each pair of arms once", src)
    used = {a for c in checks for a in (c.x, c.y)}
    if unused := [a for a in names if a not in used]:
        raise PlanError(f"arms.{unused[0]}", unused[0], "allowed: arms that a check compares", src)


def _read_paired(raw: dict, src: str, sha: str) -> PlanFile:
    """The paired format: ``pairing: seed``, checks by name (``pairs_per_look``; a "≤" check's ``margin``
    per measure), and ``claims:`` whose ``rule`` combines check names with ``{all: [...]}`` / ``{any: [...]}``."""
    top = ("name", "text", "pairing", "alpha", "measures", "scale", "seeds", "arms", "checks", "claims")
    _keys(raw, "", top, ("name", "alpha", "seeds", "arms", "checks", "claims"), src)
    if raw.get("pairing", "seed") != "seed":
        raise PlanError("pairing", raw["pairing"], "allowed: seed (a plan with claims: is paired; an unpaired plan "
                        "states one claim: and a list of checks)", src)
    name, alpha, measures, scale, seeds, arms = _common(raw, src)
    names = [a.name for a in arms]
    checks_raw = raw["checks"]
    if not isinstance(checks_raw, dict) or not checks_raw:
        raise PlanError("checks", checks_raw, "allowed: a mapping of check names to {x, y, expect, pairs_per_look, "
                        "max_looks}", src)
    checks = []
    for cn, c in checks_raw.items():
        key = f"checks.{cn}"
        if not isinstance(cn, str) or not _NAME.match(cn):
            raise PlanError(key, cn, "allowed: a check name of lower-case letters, digits and _", src)
        _keys(c, key, ("x", "y", "expect", "margin", "pairs_per_look", "max_looks"),
              ("x", "y", "expect", "pairs_per_look", "max_looks"), src)
        _sides(c, key, names, src)
        if c["expect"] not in PAIRED_EXPECTS:
            raise PlanError(f"{key}.expect", c["expect"], f"allowed: {', '.join(PAIRED_EXPECTS)}", src)
        margin: tuple[tuple[str, float], ...] = ()
        if c["expect"] == "≤":
            m = c.get("margin")
            if not isinstance(m, dict) or set(m) != set(measures) or not all(
                    _number(v) and 0 < v < 1 for v in m.values()):
                raise PlanError(f"{key}.margin", m, f"allowed: per measure ({', '.join(measures)}) a margin in "
                                "(0, 1), in success-rate units (\"≤\" is supported only within it)", src)
            margin = tuple((mm, float(m[mm])) for mm in measures)
        elif "margin" in c:
            raise PlanError(f"{key}.margin", c["margin"], "allowed: only on a \"≤\" check", src)
        checks.append(_sized(PlanCheck(c["x"], c["y"], c["expect"],
                                       _int(c["pairs_per_look"], f"{key}.pairs_per_look", 2, src),
                                       _int(c["max_looks"], f"{key}.max_looks", 1, src), cn, margin), key, seeds, src))
    _every_arm_used(checks, names, src)
    index = {c.name: i for i, c in enumerate(checks)}

    def rule(v: Any, key: str, depth: int = 0) -> Rule | int:
        if isinstance(v, str) and v in index:
            return index[v]
        if isinstance(v, dict) and len(v) == 1 and next(iter(v)) in ("all", "any") and depth < 10:
            op, parts = next(iter(v.items()))
            if isinstance(parts, list) and parts:
                return Rule(op, tuple(rule(p, f"{key}.{op}[{j}]", depth + 1) for j, p in enumerate(parts)))
        raise PlanError(key, v, f"allowed: a check's name ({', '.join(index)}), or {{all: [...]}} / {{any: [...]}} "
                        f"of them{_suggest(v, list(index)) if isinstance(v, str) else ''}", src)

    claims_raw = raw["claims"]
    if not isinstance(claims_raw, dict) or not claims_raw:
        raise PlanError("claims", claims_raw, "allowed: a mapping of the paper's figures to {text, rule}", src)
    claims = []
    for fig, c in claims_raw.items():
        key = f"claims.{fig}"
        _keys(c, key, ("text", "rule"), ("text", "rule"), src)
        claims.append(PlanClaim(str(fig), str(c["text"]), rule(c["rule"], f"{key}.rule")))
    if unused := [c.name for i, c in enumerate(checks) if not any(i in rule_checks(f.rule) for f in claims)]:
        raise PlanError(f"checks.{unused[0]}", unused[0], "allowed: checks that a claim's rule names", src)
    return PlanFile(src, sha, name, ", ".join(f.figure for f in claims), str(raw.get("text", "")), alpha, measures,
                    "all", scale, seeds, tuple(arms), tuple(checks), "seed", tuple(claims))


def history(looks: Sequence[dict[str, Any]], H: int) -> tuple[list[list[float]], list[list[float]], list[str]]:
    """Per hypothesis: its z's and fractions at the looks it was tested, and its latest stop reason."""
    z: list[list[float]] = [[] for _ in range(H)]
    t: list[list[float]] = [[] for _ in range(H)]
    stop = ["open"] * H
    for look in looks:
        for h, rec in enumerate(look["hypotheses"]):
            if rec.get("tested"):
                z[h].append(rec["z"])
                t[h].append(rec["t"])
            stop[h] = rec["stop"]
    return z, t, stop


def open_checks(plan: PlanFile, looks: Sequence[dict[str, Any]]) -> list[int]:
    """The checks one of whose hypotheses (a measure, in some claim's family) is still open."""
    stop = history(looks, len(plan.hypotheses()))[2]
    return sorted({i for (i, _), s in zip(plan.hypotheses(), stop) if s == "open"})


def targets(plan: PlanFile, looks: Sequence[dict[str, Any]]) -> tuple[int, dict[int, int], dict[str, int]]:
    """The next look k, the cumulative seeds (pairs) per arm each open check uses at it, and per arm the
    most seeds any of them needs: an arm stops training once every check that uses it has stopped."""
    k = len(looks) + 1
    per_check = {i: min(k * plan.checks[i].seeds_per_look, plan.checks[i].max_seeds)
                 for i in open_checks(plan, looks) if k <= plan.checks[i].max_looks}
    per_arm: dict[str, int] = {}
    for i, n in per_check.items():
        for a in (plan.checks[i].x, plan.checks[i].y):
            per_arm[a] = max(per_arm.get(a, 0), n)
    return k, per_check, per_arm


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
    stops = PAIRED_STOPS if plan.paired else STOPS
    if rec.get("stop") not in stops:
        return f"stop = {rec.get('stop')!r}; allowed: {', '.join(stops)}"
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
    if plan.paired:
        want["family"] = plan.the_claims()[plan.families()[h]].figure
    if diff := [f"{key} = {rec.get(key)!r} (the plan's: {v!r})" for key, v in want.items() if rec.get(key) != v]:
        return "; ".join(diff)
    if plan.paired:
        return _check_paired(plan, k, ch, rec)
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


def _check_paired(plan: PlanFile, k: int, ch: PlanCheck, rec: dict[str, Any]) -> str | None:
    """A paired record's statistics (``_check_record`` has checked its identity): the median X − Y and
    its repeated CI in [−1, 1] (success rates differ by at most 1), the share of seeds X beats Y in [0, 1],
    its pairs and seeds."""
    for key in ("diff", "lo", "hi"):
        if not _number(rec.get(key)) or not -1 <= rec[key] <= 1:
            return f"{key} = {rec.get(key)!r}; allowed: a number in [-1, 1] (a difference of success rates)"
    if not rec["lo"] <= rec["diff"] <= rec["hi"]:
        return f"the CI [{rec['lo']}, {rec['hi']}] does not hold the median difference {rec['diff']}"
    for key in ("p_improve", "p_exact"):
        if not _unit(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a number in [0, 1]"
    for key in ("z", "t", "bound", "median_x", "median_y"):
        if not _number(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a finite number"
    if not 0 < rec["t"] <= 1 or rec["bound"] <= 0:
        return f"t = {rec['t']}, bound = {rec['bound']}; allowed: t in (0, 1], bound > 0"
    n = rec.get("n_pairs")
    if not _is_int(n, 1) or n > ch.max_seeds or rec.get("n_x") != n or rec.get("n_y") != n:
        return f"n_pairs = {n!r}; allowed: 1 to the check's {ch.max_seeds} pairs, as n_x and n_y"
    if not _is_int(rec.get("look"), 1) or rec["look"] > k or (rec["tested"] and rec["look"] != k):
        return f"look = {rec.get('look')!r} in look {k}"
    if "stop_look" in rec and (not _is_int(rec["stop_look"], 1) or rec["stop_look"] > k):
        return f"stop_look = {rec['stop_look']!r} in look {k}"
    seeds = rec.get("seeds")
    if not isinstance(seeds, list) or len(seeds) != n or not all(s in plan.seeds for s in seeds) \
            or len(set(seeds)) != n:
        return f"seeds: allowed: the {n} distinct seeds of its pairs, of the plan's seed list"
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
    p_improve: float = math.nan  # P(X > Y); paired: the share of seeds at which X beats Y
    lo: float = math.nan  # the repeated CI at the level in force when it was last tested: of P(X > Y); paired,
    hi: float = math.nan  # of the median difference X − Y (``diff``)
    p_adjusted: float = math.nan  # at the latest look (α recycled from the others since)
    family: str = ""  # a paired plan's claim (its Holm family)
    diff: float = math.nan  # paired: the Hodges–Lehmann median of X − Y, in success-rate units

    @property
    def paired(self) -> bool:
        return not math.isnan(self.diff)


@dataclass(frozen=True)
class PlanState:
    plan: PlanFile
    looks: int
    checks: tuple[CheckState, ...]

    @property
    def open(self) -> bool:
        return not self.looks or any(c.stop == "open" for c in self.checks)

    def claim_verdicts(self) -> list[tuple[str, str]]:
        """Per claim of the plan, its verdict: its rule (``analysis.verdicts.evaluate``, as
        ``analysis.claims`` combines a claim's checks) over its checks' outcomes, a check holding only on
        every measure; "open" while one of its checks takes seeds."""
        out = []
        for j, f in enumerate(self.plan.the_claims()):
            mine = [c for c, fam in zip(self.checks, self.plan.families()) if fam == j]
            if not self.looks or any(c.outcome == "open" for c in mine):
                out.append((f.figure, "open"))
                continue
            per_check = {i: combine("all", [truth(c.outcome) for c in mine if c.check == ch])
                         for i, ch in enumerate(self.plan.checks)}
            out.append((f.figure, evaluate(f.rule, per_check)))
        return out

    def verdict(self) -> str:
        """The plan's claim's verdict, as decision.md words it ("open" while a check takes seeds); a paired
        plan's, per claim ("Fig. 3: supported; Fig. 4: open")."""
        verdicts = self.claim_verdicts()
        if not self.plan.paired:
            return said(verdicts[0][1], [c.outcome for c in self.checks])
        if all(v == "open" for _, v in verdicts):
            return "open"
        return "; ".join(f"{f}: {v}" for f, v in verdicts)


def plan_state(plan: PlanFile, looks: Sequence[dict[str, Any]]) -> PlanState:
    out = []
    figures = [f.figure for f in plan.the_claims()]
    for h, ((i, m), f) in enumerate(zip(plan.hypotheses(), plan.families())):
        ch = plan.checks[i]
        family = figures[f] if plan.paired else ""
        tested = [lk["hypotheses"][h] for lk in looks if lk["hypotheses"][h]["tested"]]
        if not tested:
            out.append(CheckState(ch, m, 0, "open", None, "open", family=family))
            continue
        at, now = tested[-1], looks[-1]["hypotheses"][h]
        out.append(CheckState(ch, m, len(tested), now["stop"], now.get("stop_look"), outcome(ch.expect, now),
                              at["n_x"], at["n_y"], tuple(at["seeds"]), at["p_improve"], at["lo"], at["hi"],
                              now["p_adjusted"], family, at.get("diff", math.nan)))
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
