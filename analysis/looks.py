"""The looks of a plan, recorded in ``<data>/<plan>/looks.json`` by ``python -m analysis.decide``, read back.

Each look records the runs it counted and one record per check × measure: its statistics and stop
reason. ``read_looks`` is the one reader (decide's and the README's): it refuses a ``looks.json`` the
runner could not have written for that plan, or for a plan or arm changed since its first record.
``plan_state`` summarises each check at its latest look: looks taken, seeds per arm, the stop reason,
the effect with its repeated CI and the adjusted p, in ``analysis.verdicts``' words, which
``analysis.claims`` renders into ``reports/README.md`` and ``analysis.plan_tables`` into decision.md.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from cher_sweep.layout import LOOKS_FILE

from .load import AnalysisError
from .plan_file import Plan, PlanCheck, PlanError, PlanFile, is_int, is_number, read_plan
from .verdicts import combine, evaluate, outcome, said, truth

STOPS = ("open", "separated", "large effect ruled out", "last look")
PAIRED_STOPS = ("open", "separated", "x better", "last look")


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
    return look_targets(plan, len(looks) + 1, open_checks(plan, looks))


def look_targets(plan: PlanFile, k: int, open_idx: Sequence[int]) -> tuple[int, dict[int, int], dict[str, int]]:
    """``targets`` at look k with the checks ``open_idx`` (indices into plan.checks) still open."""
    per_check = {i: min(k * plan.checks[i].seeds_per_look, plan.checks[i].max_seeds)
                 for i in open_idx if k <= plan.checks[i].max_looks}
    per_arm: dict[str, int] = {}
    for i, n in per_check.items():
        for a in plan.checks[i].uses():
            per_arm[a] = max(per_arm.get(a, 0), n)
    return k, per_check, per_arm


# --------------------------------------------------------------------------------------
# looks.json


def _unit(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and 0 <= v <= 1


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
        if not is_number(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a finite number"
    if not 0 < rec["t"] <= 1 or rec["bound"] <= 0 or rec["se"] <= 0:
        return f"t = {rec['t']}, bound = {rec['bound']}, se = {rec['se']}; allowed: t in (0, 1], bound > 0, se > 0"
    for key in ("n_x", "n_y"):
        if not is_int(rec.get(key), 1) or rec[key] > ch.max_seeds:
            return f"{key} = {rec.get(key)!r}; allowed: 1 to the check's {ch.max_seeds} seeds"
    if not is_int(rec.get("look"), 1) or rec["look"] > k or (rec["tested"] and rec["look"] != k):
        return f"look = {rec.get('look')!r} in look {k}"
    if "stop_look" in rec and (not is_int(rec["stop_look"], 1) or rec["stop_look"] > k):
        return f"stop_look = {rec['stop_look']!r} in look {k}"
    seeds = rec.get("seeds")
    if not isinstance(seeds, list) or not all(s in plan.seeds for s in seeds) or len(set(seeds)) != len(seeds):
        return "seeds: allowed: distinct seeds of the plan's seed list"
    return None


def _check_spread(ch: PlanCheck, rec: dict[str, Any]) -> str | None:
    """A spread record's own statistics: its arms, Kendall's W and p in [0, 1], a median and a mean rank
    per arm, the range of the medians, the best and worst arm."""
    k = len(ch.group)
    if rec.get("arms") != list(ch.group):
        return f"arms = {rec.get('arms')!r} (the plan's: {list(ch.group)!r})"
    for key in ("w", "p_exact", "diff"):
        if not _unit(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a number in [0, 1]"
    med, ranks = rec.get("medians"), rec.get("mean_ranks")
    if not isinstance(med, list) or len(med) != k or not all(_unit(v) for v in med):
        return f"medians = {med!r}; allowed: {k} success rates, one per arm"
    if not isinstance(ranks, list) or len(ranks) != k or not all(is_number(r) and 1 <= r <= k for r in ranks):
        return f"mean_ranks = {ranks!r}; allowed: {k} numbers in [1, {k}], one per arm"
    if not math.isclose(rec["diff"], max(med) - min(med), abs_tol=1e-9):
        return f"diff = {rec['diff']!r}, not the range of the medians {max(med) - min(med)!r}"
    if rec.get("best") not in ch.group or rec.get("worst") not in ch.group:
        return f"best = {rec.get('best')!r}, worst = {rec.get('worst')!r}; allowed: arms of the check"
    return None


def _check_paired(plan: PlanFile, k: int, ch: PlanCheck, rec: dict[str, Any]) -> str | None:
    """A paired record's statistics (``_check_record`` has checked its identity): the median X − Y and
    its repeated CI in [−1, 1] (success rates differ by at most 1), the share of seeds X beats Y in [0, 1],
    its pairs and seeds; a spread record's by ``_check_spread``."""
    if ch.spread:
        why = _check_spread(ch, rec)
        if why:
            return why
        return _check_common(plan, k, ch, rec, ("z", "t", "bound"))
    for key in ("diff", "lo", "hi"):
        if not is_number(rec.get(key)) or not -1 <= rec[key] <= 1:
            return f"{key} = {rec.get(key)!r}; allowed: a number in [-1, 1] (a difference of success rates)"
    if not rec["lo"] <= rec["diff"] <= rec["hi"]:
        return f"the CI [{rec['lo']}, {rec['hi']}] does not hold the median difference {rec['diff']}"
    for key in ("p_improve", "p_exact"):
        if not _unit(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a number in [0, 1]"
    return _check_common(plan, k, ch, rec, ("z", "t", "bound", "median_x", "median_y"))


def _check_common(plan: PlanFile, k: int, ch: PlanCheck, rec: dict[str, Any], numbers: Sequence[str]) -> str | None:
    """What every paired record holds: its finite numbers, its fraction and bound, pairs, look and seeds."""
    for key in numbers:
        if not is_number(rec.get(key)):
            return f"{key} = {rec.get(key)!r}; allowed: a finite number"
    if not 0 < rec["t"] <= 1 or rec["bound"] <= 0:
        return f"t = {rec['t']}, bound = {rec['bound']}; allowed: t in (0, 1], bound > 0"
    n = rec.get("n_pairs")
    if not is_int(n, 1) or n > ch.max_seeds or rec.get("n_x") != n or rec.get("n_y") != n:
        return f"n_pairs = {n!r}; allowed: 1 to the check's {ch.max_seeds} pairs, as n_x and n_y"
    if not is_int(rec.get("look"), 1) or rec["look"] > k or (rec["tested"] and rec["look"] != k):
        return f"look = {rec.get('look')!r} in look {k}"
    if "stop_look" in rec and (not is_int(rec["stop_look"], 1) or rec["stop_look"] > k):
        return f"stop_look = {rec['stop_look']!r} in look {k}"
    seeds = rec.get("seeds")
    if not isinstance(seeds, list) or len(seeds) != n or not all(s in plan.seeds for s in seeds) \
            or len(set(seeds)) != n:
        return f"seeds: allowed: the {n} distinct seeds of its pairs, of the plan's seed list"
    return None


def _not_decides(path: Path, why: str, for_plan: str = "") -> AnalysisError:
    """The one line for a looks.json that analysis.decide did not write (``for_plan``: " for PLAN")."""
    return AnalysisError(f"{path}: not a looks.json analysis.decide wrote{for_plan}: {why}")


def read_state(path: str | Path, for_plan: str = "") -> dict[str, Any]:
    """A looks.json, checked for its shape alone: plan, plan_sha256 and looks numbered 1, 2, …; one
    ``AnalysisError`` naming the file (and ``for_plan``, the plan it should be for) otherwise. What the
    pool needs to know of a plan's folder: how many looks it recorded."""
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


class PlanChanged(AnalysisError):
    """A looks.json recorded for another version of its plan: the plan (or the record) changed after the
    first look. Read for the README it names the looks.json; ``analysis.decide`` words it as the plan's
    mistake (``as_plan_error``)."""

    def __init__(self, path: Path, plan: PlanFile, recorded: str):
        self.path, self.plan, self.recorded = path, plan, recorded
        super().__init__(f"{path}: recorded for plan SHA-256 {recorded[:12]}…, but {plan.path} is now "
                         f"{plan.sha256[:12]}…: the plan changed after its first look")

    def as_plan_error(self) -> PlanError:
        return PlanError.of_file(self.plan.path, f"changed since its first look (recorded SHA-256 "
                                 f"{self.recorded[:12]}…, now {self.plan.sha256[:12]}…, in {self.path}); a plan is "
                                 "fixed once looked at: restore it, or write a new plan")


def read_looks(path: str | Path, plan: PlanFile) -> dict[str, Any]:
    """The looks.json of ``plan``, checked whole: its shape, the plan's hash, the arms pinned at its
    first record (a ``Plan``, whose specs are loaded: a spec edited, or resolving to another configuration,
    since then), and every record (one the runner could not have written, or an impossible value: a p or
    a CI end outside [0, 1]). A plan changed since is ``PlanChanged``, an arm changed a ``PlanError`` naming
    its key; anything else one ``AnalysisError`` naming the file."""
    path, for_plan = Path(path), f" for {plan.path}"
    state = read_state(path, for_plan)
    if state["plan_sha256"] != plan.sha256:
        raise PlanChanged(path, plan, state["plan_sha256"])
    if isinstance(plan, Plan):
        _check_pins(plan, state.get("arms"), path)
    for j, look in enumerate(state["looks"]):
        if why := _check_look(plan, j + 1, look):
            raise _not_decides(path, f"looks[{j}].{why}", for_plan)
    if "early" in state:
        if why := _check_early(plan, len(state["looks"]) + 1, state["early"]):
            raise _not_decides(path, f"early{why}", for_plan)
    return state


def _check_look(plan: PlanFile, k: int, look: dict[str, Any]) -> str | None:
    """Why look k's record is not one the runner writes (its runs, then each hypothesis's record)."""
    arms = {a.name for a in plan.arms}
    runs = look.get("runs")
    if not isinstance(runs, dict) or not set(runs) <= arms or not all(
            isinstance(v, list) and all(s in plan.seeds for s in v) for v in runs.values()):
        return "runs: allowed: per arm of the plan, seeds of its seed list"
    hyps, H = look.get("hypotheses"), len(plan.hypotheses())
    if not isinstance(hyps, list) or len(hyps) != H:
        return f"hypotheses: allowed: one record per check × measure ({H})"
    for h, rec in enumerate(hyps):
        if why := _check_record(plan, k, h, rec):
            return f"hypotheses[{h}]: {why}"
    return None


def _check_early(plan: PlanFile, k: int, early: Any) -> str | None:
    """Why ``early`` (look k's claims tested before the rest of the look finished) is not one the runner
    writes: a paired plan's, at the look under way, naming some of its claims, the others' hypotheses
    carried untested."""
    figures = [f.figure for f in plan.the_claims()]
    if not plan.paired:
        return ": allowed only in a paired plan's looks.json (its claims are tested one by one)"
    if not isinstance(early, dict) or early.get("look") != k:
        got = early.get("look") if isinstance(early, dict) else early
        return f".look = {got!r}; allowed: {k}, the look under way"
    fams = early.get("families")
    if not isinstance(fams, list) or not fams or not all(isinstance(f, str) for f in fams) \
            or len(set(fams)) != len(fams) or not set(fams) <= set(figures):
        return f".families = {fams!r}; allowed: distinct claims of the plan ({', '.join(figures)})"
    if why := _check_look(plan, k, early):
        return f".{why}"
    for h, (rec, f) in enumerate(zip(early["hypotheses"], plan.families())):
        if figures[f] not in fams and rec["tested"]:
            return f".hypotheses[{h}]: tested, yet its claim {figures[f]!r} is not among the families tested early"
    return None


def _check_pins(plan: Plan, pinned: Any, path: Path) -> None:
    """The arms pinned at the plan's first record are its arms now (plans first recorded before arms were
    pinned have none)."""
    if pinned is None:
        return
    now = {a.name: a.pin() for a in plan.arms}
    if not isinstance(pinned, dict) or set(pinned) != set(now):
        raise _not_decides(path, "its arms are not the plan's", f" for {plan.path}")
    for name, was in pinned.items():
        for key, what in (("group_id", "resolves to another configuration"), ("spec_sha256", "changed")):
            if not isinstance(was, dict) or was.get(key) != now[name][key]:
                raise PlanError(f"arms.{name}.spec", now[name]["spec"], f"{what} since the plan's first record "
                                f"(pinned {key} {str((was or {}).get(key))[:12]}…, now {now[name][key][:12]}…, "
                                f"in {path}); an arm is fixed once its plan is recorded: restore it, or write a new "
                                "plan", plan.path)


def looks_path(plan: PlanFile, data: Path) -> Path:
    """Where a plan's looks are recorded: ``<data>/<plan>/looks.json``."""
    return Path(data) / plan.name / LOOKS_FILE


def write_looks(plan: PlanFile, data: Path, state: dict[str, Any]) -> Path:
    """Write the plan's looks.json whole or not at all: a session killed here leaves the previous one."""
    p = looks_path(plan, data)
    p.parent.mkdir(parents=True, exist_ok=True)
    tmp = p.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(state, indent=1, allow_nan=False) + "\n")
    tmp.replace(p)
    return p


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
    diff: float = math.nan  # paired: the Hodges–Lehmann median of X − Y, in success-rate units; a spread's:
    # the range of its arms' medians (lo, hi and p_improve stay NaN: it has no one difference)
    bound: float = math.nan  # the z boundary it was last tested against: its repeated CI's level
    median_x: float = math.nan  # X's and Y's medians over the seeds it was last tested on
    median_y: float = math.nan

    @property
    def paired(self) -> bool:
        return not math.isnan(self.diff)


@dataclass(frozen=True)
class PlanState:
    plan: PlanFile
    looks: int  # the looks recorded whole
    checks: tuple[CheckState, ...]
    early: tuple[str, ...] = ()  # the claims the look under way has tested already (looks.json's ``early``)
    counted: tuple[tuple[str, int], ...] = ()  # per arm, the most seeds a hypothesis counted at the whole looks

    @property
    def open(self) -> bool:
        return not self.looks or any(c.stop == "open" for c in self.checks)

    def targets(self) -> tuple[int, dict[int, int], dict[str, int]]:
        """``targets`` of the look under way, from the checks' states (a check is open while any of its
        measures is; one its claim's early test stopped was open when the look began)."""
        # the checks are in plan.hypotheses()' order (plan_state), as open_checks reads the records
        k = self.looks + 1
        open_idx = sorted({i for (i, _), c in zip(self.plan.hypotheses(), self.checks)
                           if c.stop == "open" or c.stop_look == k})
        return look_targets(self.plan, k, open_idx)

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
        return "; ".join(f"{f}: {said(v, [c.outcome for c in self.checks if c.family == f])}" for f, v in verdicts)


def plan_state(plan: PlanFile, looks: Sequence[dict[str, Any]], early: dict[str, Any] | None = None) -> PlanState:
    """Each check × measure at its latest test: the looks recorded, and for the claims ``early`` names
    (looks.json's record of the look under way's claims tested before its other arms finished) that look."""
    out = []
    figures = [f.figure for f in plan.the_claims()]
    ahead = set(early["families"]) if early else set()
    for h, ((i, m), f) in enumerate(zip(plan.hypotheses(), plan.families())):
        ch = plan.checks[i]
        family = figures[f] if plan.paired else ""
        recs = [lk["hypotheses"][h] for lk in looks] + ([early["hypotheses"][h]] if family in ahead else [])
        tested = [r for r in recs if r["tested"]]
        if not tested:
            out.append(CheckState(ch, m, 0, "open", None, "open", family=family))
            continue
        at, now = tested[-1], recs[-1]
        nan = math.nan
        out.append(CheckState(ch, m, len(tested), now["stop"], now.get("stop_look"), outcome(ch.expect, now),
                              at["n_x"], at["n_y"], tuple(at["seeds"]), at.get("p_improve", nan),
                              at.get("lo", nan), at.get("hi", nan), now["p_adjusted"], family, at.get("diff", nan),
                              at.get("bound", nan), at.get("median_x", nan), at.get("median_y", nan)))
    counted: dict[str, int] = {}  # seeds are taken in the plan's order, so a count is a prefix of plan.seeds
    for lk in looks:
        for (i, _), r in zip(plan.hypotheses(), lk["hypotheses"]):
            for a in plan.checks[i].uses():
                counted[a] = max(counted.get(a, 0), len(r.get("seeds", ())))
    return PlanState(plan, len(looks), tuple(out), tuple(f for f in figures if f in ahead), tuple(counted.items()))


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
        state = read_looks(found[0], plan) if found else {"looks": []}
        out.append(plan_state(plan, state["looks"], state.get("early")))
    return out
