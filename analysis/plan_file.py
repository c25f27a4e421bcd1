"""The plan file of ``python -m analysis.decide``, read and checked: ``reports/plans/<plan>.yaml``.

A plan decides a claim with seeds added in looks: its arms (one single-configuration spec each, and the
runs that existed before it), its checks (X vs Y in the direction expected, seeds or pairs per look, most
looks), the measures, α and the seed list. ``read_plan`` refuses every mistake in one ``PlanError``
naming the file and the dotted key, before the plan's hash is recorded; ``analysis.decide`` adds what
each arm's spec resolves to (``Plan``, ``Arm``), and ``analysis.looks`` reads the looks recorded for it.
"""

from __future__ import annotations

import hashlib
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Mapping, Sequence

from cher_sweep.config import MAX_SEED
from cher_sweep.schema import Allowed, ConfigError, from_mapping, suggest
from cher_sweep.yamlutil import YAMLTooBig, load_yaml

from .load import AnalysisError
from .verdicts import Rule, rule_checks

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

    x: str  # a spread check's: "" (its arms are ``group``)
    y: str
    expect: str  # ">", "≈" or "≤"; a paired plan's: ">", "≤", "≈", "≠" or "spread"
    seeds_per_look: int  # a paired plan's pairs_per_look
    max_looks: int
    name: str = ""  # a paired plan's name of the check (its key under checks:)
    # a paired "≤" or "≈" check's margin per measure, in success-rate units
    margin: tuple[tuple[str, float], ...] = ()
    group: tuple[str, ...] = ()  # a paired "spread" check's arms (k ≥ 3; the seeds are its blocks)

    def margin_of(self, measure: str) -> float:
        return dict(self.margin)[measure]

    @property
    def spread(self) -> bool:
        return self.expect == "spread"

    def uses(self) -> tuple[str, ...]:
        """The arms the check compares: (x, y), or a spread check's group."""
        return self.group if self.spread else (self.x, self.y)

    @property
    def max_seeds(self) -> int:
        return self.seeds_per_look * self.max_looks

    def label(self) -> str:
        if self.spread:
            return f"spread over {', '.join(self.group)}"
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
    """A plan file, validated (``read_plan``); ``Plan`` adds what its specs say (``analysis.plan_specs.load_plan``).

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
            for a in c.uses():
                n[a] = max(n.get(a, 0), c.seeds_per_look)
        return {a.name: self.seeds[:n[a.name]] for a in self.arms if a.name in n}


MEASURES = ("auc", "final")
EXPECTS = (">", "≈", "≤")
PAIRED_EXPECTS = (">", "≤", "≈", "≠", "spread")
MARGINED = ("≤", "≈")  # the paired checks that name a margin: supported only within it
PAIRINGS = ("seed", "none")
# A plan is a page of YAML with at most a few hundred seeds: these bound what reading one may cost.
MAX_PLAN_BYTES = 256 * 1024
MAX_PLAN_SEEDS = 10_000
SCALES = ("paper", "laptop", "smoke")
_NAME = re.compile(r"^[a-z0-9][a-z0-9_]*$")


class PlanError(AnalysisError, ConfigError):
    """A mistake in a plan file: one line naming the file and the dotted key (``ConfigError``'s form), so
    ``analysis.decide`` reports it as a configuration error and ``analysis``' CLIs as an input error."""

    @classmethod
    def of_file(cls, path: str | Path, why: str) -> "PlanError":
        """A mistake of the whole file, which no key names: "<path>: <why>" (the key "(file)" and the path as
        its value would say the path twice)."""
        e = cls("(file)", str(path), why, str(path))
        e.args = (f"{path}: {why}",)
        return e


def is_int(v: Any, lo: int) -> bool:
    return isinstance(v, int) and not isinstance(v, bool) and v >= lo


def is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


# --------------------------------------------------------------------------------------
# the file as written: frozen dataclasses that ``cher_sweep.schema.from_mapping`` reads, as it reads specs
# (unknown keys with a did-you-mean, each value coerced to its field's type, one line per mistake)

Name = Annotated[str, Allowed("lower-case letters, digits and _ (it names folders)", ok=lambda v: bool(_NAME.match(v)))]
Count = Annotated[int, Allowed("an integer ≥ 1", ok=lambda v: v >= 1)]
Looked = Annotated[int, Allowed("an integer ≥ 2", ok=lambda v: v >= 2)]
Measures = Annotated[tuple[Literal["auc", "final"], ...], Allowed(
    f"a list of distinct {', '.join(MEASURES)}", ok=lambda v: bool(v) and len(set(v)) == len(v))]


@dataclass(frozen=True)
class SeedRange:
    MAPPING_ALLOWED: ClassVar[str] = "{{start: S, count: N}}"
    start: Annotated[int, Allowed("an integer ≥ 0", ok=lambda v: v >= 0)]
    count: Count


# A seed list, bounded as cher_sweep.run's (at most MAX_PLAN_SEEDS seeds, each ≤ 2**32 − 1): a plan whose
# seeds no run would take is refused before its hash is recorded.
Seeds = Annotated[tuple[int, ...] | SeedRange, Allowed(
    f"a list of at most {MAX_PLAN_SEEDS:,} distinct integers in [0, 2**32 − 1], or {{start: S, count: N}}",
    ok=lambda v: isinstance(v, SeedRange) or (bool(v) and len(v) <= MAX_PLAN_SEEDS and len(set(v)) == len(v)
                                              and all(0 <= s <= MAX_SEED for s in v)))]


@dataclass(frozen=True)
class SourceIn:
    data: Annotated[str, Allowed("an exported sweep folder", ok=bool)]
    seeds: Seeds


@dataclass(frozen=True)
class ArmIn:
    MAPPING_ALLOWED: ClassVar[str] = "{{spec, existing}}"
    spec: Annotated[str, Allowed("a spec file", ok=bool)]
    existing: Annotated[tuple[SourceIn, ...] | None, Allowed("a list of {data: FOLDER, seeds: [...]}")] = None


@dataclass(frozen=True)
class CheckIn:
    x: str
    y: str
    expect: Annotated[Literal[">", "≈", "≤"], Allowed(", ".join(EXPECTS))]
    seeds_per_look: Looked
    max_looks: Count


@dataclass(frozen=True)
class PairedCheckIn:
    expect: Annotated[Literal[">", "≤", "≈", "≠", "spread"], Allowed(", ".join(PAIRED_EXPECTS))]
    pairs_per_look: Looked
    max_looks: Count
    x: str | None = None  # every check's but a spread's
    y: str | None = None
    arms: tuple[str, ...] | None = None  # a spread check's: its arms, k ≥ 3
    margin: Any = None  # a "≤" or "≈" check's, per measure: checked against the plan's measures


@dataclass(frozen=True)
class ClaimIn:
    text: str
    rule: Any  # a check's name, or {all: [...]} / {any: [...]} of rules: read against the plan's checks


_ALPHA = Annotated[float, Allowed("a number in (0, 0.2]", ok=lambda v: 0 < v <= 0.2)]
_SCALE = Annotated[Literal["paper", "laptop", "smoke"] | None,
                   Allowed(f"{', '.join(SCALES)} (or leave it out: each spec's own)")]


@dataclass(frozen=True)
class PlanIn:
    """An unpaired plan as written: one claim, a list of checks."""

    name: Name
    claim: str
    alpha: _ALPHA
    seeds: Seeds
    arms: Annotated[Mapping[str, ArmIn], Allowed("a mapping of arm names to {spec, existing}", ok=bool)]
    checks: tuple[CheckIn, ...]  # non-empty: checked after, so that a check's own mistake names its key
    text: str = ""
    measures: Measures = MEASURES
    combine: Annotated[Literal["all", "any"], Allowed("all (every check must hold), any (one, none contradicted)")] = "all"
    scale: _SCALE = None


@dataclass(frozen=True)
class PairedPlanIn:
    """A paired plan as written: ``pairing: seed``, checks by name, ``claims:`` with rules over them."""

    name: Name
    alpha: _ALPHA
    seeds: Seeds
    arms: Annotated[Mapping[str, ArmIn], Allowed("a mapping of arm names to {spec, existing}", ok=bool)]
    checks: Annotated[Mapping[str, PairedCheckIn], Allowed(
        "a mapping of check names to {x, y, expect, pairs_per_look, max_looks, margin} (a spread check: arms: "
        "[...] for x and y)", ok=bool)]
    claims: Annotated[Mapping[str, ClaimIn], Allowed("a mapping of the paper's figures to {text, rule}", ok=bool)]
    text: str = ""
    pairing: Annotated[Literal["seed"], Allowed("seed (a plan with claims: is paired; an unpaired plan states one "
                                                "claim: and a list of checks)")] = "seed"
    measures: Measures = MEASURES
    scale: _SCALE = None


def _seeds(v: tuple[int, ...] | SeedRange, key: str, src: str) -> tuple[int, ...]:
    if isinstance(v, tuple):
        return v
    if v.count > MAX_PLAN_SEEDS:
        raise PlanError(f"{key}.count", v.count, f"allowed: at most {MAX_PLAN_SEEDS:,} seeds", src)
    if v.start + v.count - 1 > MAX_SEED:
        raise PlanError(f"{key}.start", v.start, f"allowed: seeds ≤ 2**32 − 1 (start + count − 1 ≤ {MAX_SEED})", src)
    return tuple(range(v.start, v.start + v.count))


def _read(cls, raw: Any, src: str):
    try:
        return from_mapping(cls, raw)
    except ConfigError as e:
        raise PlanError(e.key, e.value, e.allowed, src) from None


def read_plan(path: str | Path) -> PlanFile:
    """Read and validate a plan file: everything but its specs, which ``analysis.plan_specs.load_plan``
    loads on top (one configuration per arm, one sweep name per arm). Bounded like a spec (bytes, YAML
    values and depth, seed count and range). Every mistake is one ``PlanError`` naming the file and the
    dotted key."""
    import yaml  # noqa: PLC0415

    src = str(path)
    try:
        with open(path, "rb") as f:
            blob = f.read(MAX_PLAN_BYTES + 1)
    except OSError as e:
        why = "no such file" if isinstance(e, FileNotFoundError) else f"cannot read it: {e.strerror}"
        raise PlanError.of_file(src, why) from None
    if len(blob) > MAX_PLAN_BYTES:
        raise PlanError.of_file(src, f"too big; allowed: a plan file of at most {MAX_PLAN_BYTES:,} bytes")
    try:
        raw = load_yaml(blob.decode("utf-8"))
    except UnicodeDecodeError:
        raise PlanError.of_file(src, "not UTF-8 text") from None
    except YAMLTooBig as e:
        raise PlanError.of_file(src, str(e)) from None
    except yaml.YAMLError as e:
        line = getattr(getattr(e, "problem_mark", None), "line", None)
        raise PlanError.of_file(src, f"not valid YAML{f' (line {line + 1})' if line is not None else ''}") from None
    sha = hashlib.sha256(blob).hexdigest()
    if isinstance(raw, dict) and "claims" in raw:
        return _paired(_read(PairedPlanIn, raw, src), src, sha)
    plan = _read(PlanIn, raw, src)
    if not plan.checks:
        raise PlanError("checks", [], "allowed: a non-empty list of {x, y, expect, seeds_per_look, max_looks}", src)
    seeds = _seeds(plan.seeds, "seeds", src)
    arms = _arms(plan.arms, seeds, src)
    names = [a.name for a in arms]
    checks = []
    for i, c in enumerate(plan.checks):
        key = f"checks[{i}]"
        _sides(c, key, names, src)
        checks.append(_sized(PlanCheck(c.x, c.y, c.expect, c.seeds_per_look, c.max_looks), key, seeds, src))
    _every_arm_used(checks, names, src)
    return PlanFile(src, sha, plan.name, plan.claim, plan.text, plan.alpha, plan.measures, plan.combine, plan.scale,
                    seeds, tuple(arms), tuple(checks))


def _arms(written: Mapping[str, ArmIn], seeds: tuple[int, ...], src: str) -> list[PlanArm]:
    arms = []
    for an, a in written.items():
        key = f"arms.{an}"
        if not isinstance(an, str) or not _NAME.match(an):
            raise PlanError(key, an, "allowed: an arm name of lower-case letters, digits and _", src)
        existing = []
        for j, s in enumerate(a.existing or ()):
            k2 = f"{key}.existing[{j}]"
            ss = _seeds(s.seeds, f"{k2}.seeds", src)
            if not set(ss) <= set(seeds):
                raise PlanError(f"{k2}.seeds", list(ss), f"allowed: seeds of the plan's seed list "
                                f"({seeds[0]}…{seeds[-1]})", src)
            existing.append(Source(s.data, ss))
        arms.append(PlanArm(an, a.spec, tuple(existing)))
    return arms


def _sides(c: CheckIn | PairedCheckIn, key: str, names: list[str], src: str) -> None:
    for side in ("x", "y"):
        if getattr(c, side) not in names:
            raise PlanError(f"{key}.{side}", getattr(c, side), f"allowed: an arm ({', '.join(names)})"
                            f"{suggest(str(getattr(c, side)), names)}", src)
    if c.x == c.y:
        raise PlanError(f"{key}.y", c.y, "allowed: an arm other than x", src)


def _group(c: PairedCheckIn, key: str, names: list[str], src: str) -> tuple[str, ...]:
    """A paired check's arms: x and y (checked by ``_sides``), or a spread check's ``arms`` (k ≥ 3 distinct
    arms of the plan, and no x or y)."""
    if c.expect != "spread":
        if c.arms is not None:
            raise PlanError(f"{key}.arms", list(c.arms), "allowed: only on a spread check (this one compares x "
                            "with y)", src)
        for side in ("x", "y"):
            if getattr(c, side) is None:
                raise PlanError(f"{key}.{side}", None, f"allowed: an arm ({', '.join(names)})", src)
        _sides(c, key, names, src)
        return ()
    for side in ("x", "y"):
        if getattr(c, side) is not None:
            raise PlanError(f"{key}.{side}", getattr(c, side), "allowed: none on a spread check (its arms: "
                            "arms: [...])", src)
    group = c.arms or ()
    if len(group) < 3 or len(set(group)) != len(group):
        raise PlanError(f"{key}.arms", list(group), "allowed: 3 or more distinct arms (two arms: a \"≠\" check)",
                        src)
    for j, a in enumerate(group):
        if a not in names:
            raise PlanError(f"{key}.arms[{j}]", a, f"allowed: an arm ({', '.join(names)}){suggest(str(a), names)}",
                            src)
    return tuple(group)


def _sized(ch: PlanCheck, key: str, seeds: tuple[int, ...], src: str) -> PlanCheck:
    if ch.max_seeds > len(seeds):
        raise PlanError(f"{key}.max_looks", ch.max_looks, f"allowed: seeds_per_look × max_looks ≤ the "
                        f"{len(seeds)} seeds of the seed list", src)
    return ch


def _every_arm_used(checks: Sequence[PlanCheck], names: list[str], src: str) -> None:
    if len({c.uses() for c in checks}) != len(checks):
        raise PlanError("checks", [c.label() for c in checks], "allowed: each pair of arms once", src)
    used = {a for c in checks for a in c.uses()}
    if unused := [a for a in names if a not in used]:
        raise PlanError(f"arms.{unused[0]}", unused[0], "allowed: arms that a check compares", src)


def _paired(plan: PairedPlanIn, src: str, sha: str) -> PlanFile:
    """The paired format: checks by name (``pairs_per_look``; a "≤" check's ``margin`` per measure), and
    ``claims:`` whose ``rule`` combines check names with ``{all: [...]}`` / ``{any: [...]}``."""
    seeds = _seeds(plan.seeds, "seeds", src)
    arms = _arms(plan.arms, seeds, src)
    names = [a.name for a in arms]
    measures = plan.measures
    checks = []
    for cn, c in plan.checks.items():
        key = f"checks.{cn}"
        if not isinstance(cn, str) or not _NAME.match(cn):
            raise PlanError(key, cn, "allowed: a check name of lower-case letters, digits and _", src)
        group = _group(c, key, names, src)
        margin: tuple[tuple[str, float], ...] = ()
        if c.expect in MARGINED:
            m = c.margin
            if not isinstance(m, dict) or set(m) != set(measures) or not all(
                    is_number(v) and 0 < v < 1 for v in m.values()):
                raise PlanError(f"{key}.margin", m, f"allowed: per measure ({', '.join(measures)}) a margin in "
                                f"(0, 1), in success-rate units (\"{c.expect}\" is supported only within it)", src)
            margin = tuple((mm, float(m[mm])) for mm in measures)
        elif c.margin is not None:
            raise PlanError(f"{key}.margin", c.margin, "allowed: only on a \"≤\" or \"≈\" check", src)
        checks.append(_sized(PlanCheck(c.x or "", c.y or "", c.expect, c.pairs_per_look, c.max_looks, cn, margin,
                                       group), key, seeds, src))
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
                        f"of them{suggest(v, list(index)) if isinstance(v, str) else ''}", src)

    claims = [PlanClaim(str(fig), c.text, rule(c.rule, f"claims.{fig}.rule")) for fig, c in plan.claims.items()]
    if unused := [c.name for i, c in enumerate(checks) if not any(i in rule_checks(f.rule) for f in claims)]:
        raise PlanError(f"checks.{unused[0]}", unused[0], "allowed: checks that a claim's rule names", src)
    return PlanFile(src, sha, plan.name, ", ".join(f.figure for f in claims), plan.text, plan.alpha, measures,
                    "all", plan.scale, seeds, tuple(arms), tuple(checks), "seed", tuple(claims))


@dataclass(frozen=True)
class Arm(PlanArm):
    """An arm with what its spec resolves to (``analysis.plan_specs.load_plan``)."""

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
    """A plan whose arms' specs are loaded (``analysis.plan_specs.load_plan``)."""

    arms: tuple[Arm, ...]

    def arm(self, name: str) -> Arm:
        return next(a for a in self.arms if a.name == name)


def plan_env(plan: PlanFile, root: Path = Path(".")) -> str:
    """The env every arm's spec names (``base.env``), read as plain YAML (safe_load: no code runs)."""
    import yaml

    envs = {yaml.safe_load((root / a.spec).read_text()).get("base", {}).get("env") for a in plan.arms}
    return ", ".join(sorted(str(e) for e in envs))
