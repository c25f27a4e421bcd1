"""The first screen of ``reports/README.md``: one row per claim and env, with what decided it.

Each row gives the claim's verdict in words that keep apart *supported*, *contradicted* (a part failed:
separated the wrong way, or a "≈" pair separated), *a large gain ruled out* (the seeds exclude a large
gain, not a small one) and *cannot tell*; the evidence that decided each part (a preregistered plan and its
look, with its pairs or seeds per arm, where one stopped it; otherwise the sweep's exploratory test); the
effect of each deciding check in success-rate units with its CI; and the budget in env steps beside the
paper's. Rows come from ``claims.with_plans`` (the claims of ``claims.CLAIMS`` on their own env), then
one row per claim of each paired plan on another env (``handreach_ablations``: Fig. 3-5 on HandReach).

Effects: a paired plan's check records the Hodges–Lehmann median of X − Y per seed and its repeated CI;
an unpaired plan's records P(X > Y), so its effect is computed here from the same runs, the two-sample
shift with its CI at the boundary the check was last tested against (``effects.shift``); a spread gives
the range of its arms' medians. A part the sweep decided gives the same two-sample shift with its 95 % CI,
marked exploratory. ``overview`` draws every row's effects as one forest plot (``plots.plot_effects``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from cher_sweep.config import SCALE_PRESETS, env_family
from cher_sweep.metrics import core_hours

from . import effects
from .looks import CheckState, PlanState
from .paired_design import deciding_looks
from .paired_look import claim_missing
from .plan_file import plan_env, seed_ranges
from .plan_runs import arm_runs, mean_trial_s
from .plan_specs import load_plan
from .verdicts import FAILS, HOLDS, OPEN, combine, evaluate, rule_checks, said, truth

MARKERS = ("<!-- answer:begin -->", "<!-- answer:end -->")
MEASURE = {"auc": "AUC", "final": "final"}


@dataclass(frozen=True)
class Row:
    claim: str
    env: str
    budget: str
    verdict: str
    evidence: str
    effects: tuple  # of Effect: the deciding checks'
    figure: str  # a link relative to the README, or ""
    plotted: tuple = ()  # of Effect: every check's, the sweep's undecided pairs too (the claim's forest plot)
    slug: str = ""  # the claim's forest plot's name under claims/, or "" (none)
    tag: str = ""  # what sets this row apart from the same claim's other row on its env ("fresh seeds")

    @property
    def name(self) -> str:
        """The claim's short name, "Fig. 4": its text up to the colon, less the row's tag."""
        name = self.claim.split(":")[0]
        return name.removesuffix(f", {self.tag}") if self.tag else name

    def label(self, exploratory: bool = False) -> str:
        """"Fig. 4 (HandReach, fresh seeds)": the name with env and tag in one parenthesis, so that a list of
        labels joined by commas still reads as a list."""
        parts = [self.env.removesuffix("-v4").removesuffix("-v3"), self.tag, "exploratory" if exploratory else ""]
        return f"{self.name} ({', '.join(p for p in parts if p)})"

    @property
    def effect(self) -> str:
        return effect_text(self.effects)


def verdict_words(verdict: str, outcomes: Sequence[str], pending: Sequence[str] = (),
                  exploratory: bool = False) -> str:
    """The claim's verdict for the first screen, from its rule's verdict and the outcomes it combined;
    ``exploratory``: no plan decided any part of it (the sweep's seeds alone), which it says, with the plans
    that still take seeds."""
    if verdict in (HOLDS, FAILS):
        head, _, rest = said(verdict, outcomes).partition(" (")
        words = f"**{head}**" + (f" ({rest}" if rest else "")
        if exploratory:
            words += " (exploratory: the sweep's seeds"
            words += f"; {', '.join(f'`{p}`' for p in pending)} takes seeds)" if pending else ")"
        return words
    if pending:
        return f"cannot tell yet ({', '.join(f'`{p}`' for p in pending)} takes seeds)"
    return "cannot tell" if verdict == OPEN else verdict


def paper_steps(env: str, steps: float) -> float:
    """The paper's budget for ``env``, from the laptop run's measured ``steps``: both presets share the
    rollouts per worker and the episode length, so the ratio is of epochs × cycles × workers."""
    fam = env_family(env)
    p, lap = SCALE_PRESETS["paper"][fam], SCALE_PRESETS["laptop"][fam]
    ratio = (p["epochs"] * p["cycles"] * p["workers"]) / (lap["epochs"] * lap["cycles"] * lap["workers"])
    return steps * ratio


def budget_cell(env: str, steps: float | None) -> str:
    if steps is None or math.isnan(steps):
        return "—"
    paper = paper_steps(env, steps)
    return f"{steps:,.0f} env steps ({steps / paper:.1%} of the paper's {paper:,.0f})"


@dataclass(frozen=True)
class Effect:
    """One deciding check × measure's effect, X − Y in success-rate units (a spread: the range of its
    arms' medians, no CI), and what it rests on."""

    check: str  # "cher − her", or a spread's label
    measure: str  # "AUC" | "final"
    est: float
    lo: float = math.nan
    hi: float = math.nan
    source: str = ""  # the plan or sweep
    exploratory: bool = False  # a sweep's test, not a preregistered plan's
    outcome: str = ""

    @property
    def unbounded(self) -> bool:
        """Its CI is every difference success rates can have: the exact test at the level in force excludes
        no value with so few pairs."""
        return effects.unbounded(self.lo, self.hi)

    def text(self) -> str:
        if math.isnan(self.lo):
            return f"{self.measure}: medians range {self.est:.3f}"
        if self.unbounded:
            return f"{self.measure} {self.est:+.3f}"  # effect_text says why there is no CI
        return f"{self.measure} {self.est:+.3f} {effects.ci_text(self.lo, self.hi)}"


def effect_text(effs: Sequence[Effect]) -> str:
    """"cher − her: AUC +0.098 [+0.030, +0.180], final …; …", a sweep's marked exploratory; a check whose
    CIs bound nothing yet: "cher − her: AUC +0.049, final +0.058 (no CI yet: too few pairs to bound it)"."""
    by: dict[tuple[str, bool], list[Effect]] = {}
    for e in effs:
        by.setdefault((e.check, e.exploratory), []).append(e)
    return "; ".join(f"{c}: " + ", ".join(e.text() for e in es)
                     + (" (no CI yet: too few pairs to bound it)" if any(e.unbounded for e in es) else "")
                     + (" (exploratory)" if x else "") for (c, x), es in by.items()) or "—"


def _effect(name: str, c: CheckState, values: dict[tuple[str, str], dict[int, float]]) -> Effect:
    """One plan check × measure's effect in success-rate units."""
    m, ch = MEASURE[c.measure], c.check
    head = ch.label() if ch.spread else f"{ch.x} − {ch.y}"
    src = f"plan {name}, look {c.stop_look or c.looks}"
    if ch.spread:
        return Effect(head, m, c.diff, source=src, outcome=c.outcome)
    if c.paired:
        return Effect(head, m, c.diff, c.lo, c.hi, src, outcome=c.outcome)
    xs, ys = values.get((ch.x, c.measure)), values.get((ch.y, c.measure))
    if xs and ys and not math.isnan(c.bound):
        x = np.array([xs[sd] for sd in c.seeds if sd in xs])
        y = np.array([ys[sd] for sd in c.seeds if sd in ys])
        est, lo, hi = effects.shift(x, y, c.bound)
        return Effect(head, m, est, lo, hi, src, outcome=c.outcome)
    return Effect(head, m, c.median_x - c.median_y, source=src, outcome=c.outcome)


def check_effects(name: str, cs: Sequence[CheckState], values) -> list[Effect]:
    return [_effect(name, c, values) for c in cs]


def _pairs(c: CheckState) -> str:
    return f"{c.n_x} pairs" if c.paired or c.check.spread else f"{c.n_x} vs {c.n_y} seeds"


def outcome_summary(by_check: dict[str, list[CheckState]]) -> str:
    """Which of a plan's checks went which way, for a claim check it decides through several (B5's ten
    switches, each ≈ the authors'): "contradicted: paper, relabel_all; supported: no_quirk, …", each named
    by its X arm, contradicted first. A check whose measures disagree is listed under each of their outcomes."""
    by_outcome: dict[str, list[str]] = {}
    for cs in by_check.values():
        head = cs[0].check.label() if cs[0].check.spread else cs[0].check.x
        for o in dict.fromkeys(c.outcome for c in cs):
            by_outcome.setdefault(o, []).append(head)
    order = sorted(by_outcome, key=lambda o: (truth(o) != FAILS, truth(o) != HOLDS))
    return "; ".join(f"{o}: {', '.join(by_outcome[o])}" for o in order)


def plan_evidence(name: str, cs: Sequence[CheckState]) -> str:
    c = cs[0]
    if not c.looks:
        return f"plan `{name}`: no look yet"
    at = f"stopped at look {c.stop_look}" if c.stop != "open" else f"open after look {c.looks}"
    return f"plan `{name}` ({at}, {_pairs(c)})"


def look_progress(s: PlanState, data: Path) -> str:
    """"look 2 under way: 10 of its 25 runs committed": the runs the next look adds (each arm's seeds after
    those the looks so far counted, to the most pairs an open check of it needs) that are exported under
    ``data``; "" once the plan is done."""
    k, _, per_arm = s.targets()
    if not per_arm:
        return ""
    counted = dict(s.counted)
    plan = load_plan(s.plan.path)
    new = {a: set(plan.seeds[counted.get(a, 0):n]) for a, n in per_arm.items()}
    have = sum(len(set(arm_runs(plan, plan.arm(a), data, s.looks)) & seeds) for a, seeds in new.items())
    return f"look {k} under way: {have} of its {sum(map(len, new.values()))} runs committed"


def claim_waits(s: PlanState, data: Path) -> dict[str, str]:
    """Per claim tested at the look under way and not yet at it: the runs its test there still waits for,
    and their cost: "tested at it once cher 108–109, her 108–109 are in (≈ 1.3 core-hours)". A reader of a
    multi-claim plan learns when *this* claim is answered, not only how far the whole look is (its other
    claims' arms may train for hours more). The cost is each arm's mean trial core-time over its finished
    runs (``plan_runs.mean_trial_s``); a trial in flight counts whole, so it is an upper estimate."""
    _, per_check, _ = s.targets()
    plan = load_plan(s.plan.path)
    figures = [f.figure for f in plan.the_claims()]
    runs = {a.name: arm_runs(plan, a, data, s.looks) for a in plan.arms}
    out = {}
    for f, left in claim_missing(plan, per_check, runs).items():
        if figures[f] in s.early:
            continue
        if not left:
            out[figures[f]] = "its runs for it are all committed: the next `decide` tests it"
            continue
        costs = [mean_trial_s(runs[a]) for a in left]
        cost = ("" if None in costs else
                f" (≈ {core_hours(sum(c * len(v) for c, v in zip(costs, left.values()))):.1f} core-hours)")
        out[figures[f]] = ("tested at it once " + ", ".join(f"{a} {seed_ranges(v)}" for a, v in left.items())
                           + f" are in{cost}")
    return out


def plan_claim_rows(s: PlanState, env: str, steps: float | None, values, figure: str,
                    progress: str = "", waits: Mapping[str, str] | None = None) -> list[Row]:
    """A multi-claim paired plan's rows: each claim it decides, on its own env; an open one with the look
    under way's ``progress`` and what its own test there ``waits`` for (``claim_waits``)."""
    rows = []
    for (fig, v), f, first in zip(s.claim_verdicts(), s.plan.the_claims(), deciding_looks(s.plan)):
        idx = rule_checks(f.rule)
        mine = [c for c in s.checks if c.family == fig and s.plan.checks.index(c.check) in idx]
        by_check: dict[str, list[CheckState]] = {}
        for c in mine:
            by_check.setdefault(c.check.label(), []).append(c)
        tested = [cs for cs in by_check.values() if cs[0].looks]
        ahead = fig in s.early  # tested at the look under way, before the plan's other claims finished it
        at = s.looks + ahead
        if v == "open":
            words = "open: no look yet" if not at else f"open after look {at}"
            verdict = f"{words} (`{s.plan.name}` takes seeds)"
        else:
            per = {i: combine("all", [truth(c.outcome) for c in mine if c.check == ch])
                   for i, ch in enumerate(s.plan.checks)}
            verdict = verdict_words(evaluate(f.rule, per), [c.outcome for c in mine])
        pairs = max((c.n_x for c in mine if c.looks), default=0)
        evidence = f"plan `{s.plan.name}` (fresh seeds {s.plan.seeds[0]}–{s.plan.seeds[-1]}), " + (
            f"look {at} of at most {s.plan.max_looks} ({pairs} pairs)" if at else "no look tested yet")
        if ahead:
            evidence += f", tested as soon as its arms finished it (the plan's other claims still train look {at})"
        elif v == "open" and progress:
            evidence += f"; {progress}" + (f"; {waits[fig]}" if waits and fig in waits else "")
        if v == "open" and first and first[0] > at + 1:
            # the exact tests' smallest p: a reader should not wait on a look that cannot decide
            evidence += f"; no look before look {first[0]} ({first[1]} pairs) can decide it, whatever the data"
        effs = tuple(e for cs in tested for e in check_effects(s.plan.name, cs, values))
        rows.append(Row(f"{fig}, fresh seeds: {f.text}", env, budget_cell(env, steps), verdict, evidence, effs, figure,
                        tag="fresh seeds"))
    return rows


def short_answer(rows: Sequence[Row]) -> str:
    """One sentence: the claims grouped by their verdict's first words, each with its env."""
    groups: dict[str, list[str]] = {}
    for r in rows:
        word = r.verdict.strip("*").split("**")[0].split(" (")[0].split(":")[0]
        groups.setdefault(word, []).append(r.label(exploratory="exploratory" in r.verdict))
    return "**In short:** " + "; ".join(f"{w}: {', '.join(cs)}" for w, cs in groups.items()) + "."


def markdown(rows: Sequence[Row]) -> str:
    out = [short_answer(rows), "",
           "| claim | env, budget | verdict | what decided it | effect, success-rate units (CI) | figure |",
           "|---|---|---|---|---|---|"]
    for r in rows:
        fig = f"[{'plot' if r.figure.endswith('.png') else 'decision'}]({r.figure})" if r.figure else "—"
        out.append(f"| {r.claim} | {r.env}: {r.budget} | {r.verdict} | {r.evidence} | {r.effect} | {fig} |")
    return "\n".join(out) + "\n"


def arm_values(s: PlanState, data: Path) -> dict[tuple[str, str], dict[int, float]]:
    """Per (arm, measure), each counted run's value by seed: an unpaired plan's effects are computed from
    them (``_effect``). Only for plans with a tested look."""
    if not s.looks:
        return {}
    plan = load_plan(s.plan.path)
    out: dict[tuple[str, str], dict[int, float]] = {}
    for arm in plan.arms:
        runs = arm_runs(plan, arm, data, s.looks)
        for m in s.plan.measures:
            out[(arm.name, m)] = {sd: float(getattr(r, m)) for sd, r in runs.items()}
    return out


def claim_row(d, plans: dict[str, PlanState], values, steps: float | None, sweep_seeds: str,
              figure: str, slug: str = "") -> Row:
    """A claim of ``claims.CLAIMS`` (``d``: its ``claims.Decided`` after ``with_plans``) on its own env."""
    claim = d.claim
    parts, effect, quiet, everything = [], [], 0, []
    for i in range(len(claim.checks)):
        words = "spread" if claim.checks[i].expect == "spread" else f"check {i + 1} ({claim.checks[i].expect})"
        if i in d.from_plans:
            by_plan: dict[str, list[CheckState]] = {}
            for name, c in d.from_plans[i]:
                by_plan.setdefault(name, []).append(c)
            for name, cs in by_plan.items():
                by_check: dict[str, list[CheckState]] = {}
                for c in cs:
                    by_check.setdefault(c.check.label(), []).append(c)
                stops = sorted({c.stop_look for c in cs if c.stop_look})
                n = sorted({_pairs(c) for c in cs})
                parts.append(f"{words}: plan `{name}` (look {'/'.join(map(str, stops))}, {', '.join(n)})"
                             + (f": {outcome_summary(by_check)}" if len(by_check) > 1 else ""))
                effect += [e for v in by_check.values() for e in check_effects(name, v, values.get(name, {}))]
            everything += [e for e in effect if e not in everything]
            continue
        mine = [o for o in d.outcomes if o.check == i]
        told = [o for o in mine if truth(o.result) != OPEN]
        everything += [Effect(f"{o.x} − {o.y}", o.measure, *o.shift, f"sweep {claim.sweep}", True, o.result)
                       for o in mine if o.expect != "spread"]
        if not told:
            quiet += bool(mine)
            continue
        parts.append(f"{words}: sweep `{claim.sweep}` ({sweep_seeds} seeds per arm, exploratory)")
        src = f"sweep {claim.sweep}"
        if claim.checks[i].expect == "spread":
            continue  # its Kruskal–Wallis p is in the claims table below: it has no one difference
        pairs = list(dict.fromkeys((o.x, o.y) for o in told))
        for x, y in pairs[:2]:
            effect += [Effect(f"{x} − {y}", o.measure, *o.shift, src, True, o.result) for o in told if (o.x, o.y) == (x, y)]
        if len(pairs) > 2:
            parts.append(f"{len(pairs) - 2} more pairs of it in the claims table below")
    if quiet:
        parts.append(f"{quiet} more check(s) the sweep's {sweep_seeds} seeds cannot tell")
    results = d.combined if d.combined is not None else tuple(o.result for o in d.outcomes)
    pending = [name for name, s in plans.items() if s.plan.claim == claim.figure and s.open]
    verdict = verdict_words(d.verdict, results, pending, exploratory=not d.from_plans)
    plotted = any(not math.isnan(e.lo) for e in everything)  # write_claim_plots draws only these
    return Row(f"{claim.figure}: {claim.text}", claim.env, budget_cell(claim.env, steps), verdict,
               "; ".join(parts) or d.why, tuple(effect), figure if plotted else "", tuple(everything), slug)


def rows(decided: Sequence, states: Sequence[PlanState], results, data: Path, figures: dict[str, str],
         root: Path = Path("."), reports: Path = Path("reports")) -> list[Row]:
    """The first screen's rows: each claim on its own env (``decided``: ``claims.with_plans``'s), then
    each claim of a multi-claim paired plan on its env (linked to its ``decision.md`` under ``reports``,
    the README's folder). ``figures``: per claim figure, its forest plot's name (``claims/<name>.png``,
    ``write_claim_plots``); ``root``: where the plans' spec paths start."""
    frame = results.frame
    steps = {str(e): float(v) for e, v in frame.groupby("env")["env_steps"].max().items()}
    plans = {s.plan.name: s for s in states}
    values = {s.plan.name: arm_values(s, data) for s in states if s.looks and not s.plan.paired}
    out = []
    for d in decided:
        per = frame[frame["sweep"] == d.claim.sweep].groupby("group_id")["seed"].nunique()
        seeds = "—" if per.empty else str(per.min()) if per.min() == per.max() else f"{per.min()}–{per.max()}"
        slug = figures.get(d.claim.figure, "")
        out.append(claim_row(d, plans, values, steps.get(d.claim.env), seeds, f"claims/{slug}.png" if slug else "",
                             slug))
    claimed = {d.claim.figure for d in decided}
    for s in states:
        if s.plan.paired and s.plan.claim not in claimed:
            env = plan_env(s.plan, root)
            fig = f"{s.plan.name}/decision.md" if (reports / s.plan.name / "decision.md").is_file() else ""
            out += plan_claim_rows(s, env, steps.get(env), values.get(s.plan.name, {}), fig, look_progress(s, data),
                                claim_waits(s, data))
    return out


def plan_hours(states: Sequence[PlanState], data: Path) -> list[tuple[str, int, float]]:
    """Per plan with runs: the runs its own looks trained (exported under ``<data>/<plan>/``; runs it
    adopts from a sweep are that sweep's) and their core-hours (``RunValue.time_s``: CPU time, else wall)."""
    out = []
    for s in states:
        plan = load_plan(s.plan.path)
        own = (data / s.plan.name).resolve()
        runs = [r for arm in plan.arms for r in arm_runs(plan, arm, data, s.looks).values()
                if own in Path(r.where).resolve().parents]
        if runs:  # the look under way's exported runs count too
            out.append((s.plan.name, len(runs), core_hours(sum(r.time_s for r in runs))))
    return out


def forest_line(group: str, e: Effect) -> tuple[str, str, float, float, float, bool, str]:
    """``plots.plot_effects``' row for an effect with a CI. An unbounded one (``Effect.unbounded``) is its
    point alone, labelled "no CI yet": drawn from −1 to 1, it would set the axis for every claim and
    squeeze the decided effects into its middle tenth."""
    if e.unbounded:
        return group, f"{e.check}, {e.measure} (no CI yet)", e.est, math.nan, math.nan, e.exploratory, e.outcome
    return group, f"{e.check}, {e.measure}", e.est, e.lo, e.hi, e.exploratory, e.outcome


def overview(rows: Sequence[Row], path: Path) -> Path:
    """``claims/overview.png``: every row's deciding effects, plans' with their repeated CIs, sweeps'
    exploratory ones hollow, grouped by claim and env, beside its verdict."""
    from . import plots

    lines = []
    for r in rows:
        head = f"{r.label()}: {r.verdict.replace('**', '').replace('`', '')}"
        lines += [forest_line(head, e) for e in r.effects if not math.isnan(e.lo)]
    return plots.plot_effects(lines, path, "Every claim's deciding checks: X − Y in success-rate units "
                              "(filled: a preregistered plan, its repeated CI; hollow: a sweep's exploratory 95 % CI)")


def _evidence_words(r: Row) -> str:
    plans = sorted(set(re.findall(r"plan `([^`]+)`", r.evidence)))
    sweeps = sorted(set(re.findall(r"sweep `([^`]+)`", r.evidence)))
    words = [f"plan {', '.join(plans)}"] if plans else []
    words += [f"sweep {', '.join(sweeps)} (exploratory)"] if sweeps else []
    return "; ".join(words) or "no runs"


def write_claim_plots(rows: Sequence[Row], out_dir: Path) -> list[Path]:
    """``claims/<slug>.png`` per claim row with effects: every check's X − Y in success-rate units (its
    plan's with their repeated CIs, the sweep's exploratory), titled with the verdict and what it rests on."""
    from . import plots

    written = []
    for r in rows:
        lines = [forest_line(r.name, e) for e in r.plotted if not math.isnan(e.lo)]
        if r.slug and lines:
            verdict = r.verdict.replace("**", "").replace("`", "")
            written.append(plots.plot_effects(lines, out_dir / f"{r.slug}.png",
                                              f"{r.claim} ({r.env}) — {verdict}; rests on: {_evidence_words(r)}"))
    return written
