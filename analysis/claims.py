"""python -m analysis.claims DATA_DIR [--readme reports/README.md] — the paper's claims, decided.

Each claim of the paper (``CLAIMS``) names the sweep that tests it and the checks it makes: pairs of
configurations with the direction the paper states (">": X is better, "≈": alike, "≤": X is no
better), or a spread over several configurations. A pair's numbers are its row of the sweep's own
decisions (``tables.pairwise``, the same family, Holm p and "separated" as ``reports/<sweep>/stats.md``
and ``pairwise.csv``): per measure, AUC (the mean of a run's test curve: learning speed) and final
success (the last epoch), P(X > Y) with its BCa bootstrap CI and an exact / permutation Mann–Whitney p,
Holm-adjusted over the sweep's family of that env and measure (each configuration against its
references: ``tables.references``).

Outcome of a check (``outcome``), with LARGE = 0.71, Vargha and Delaney's "large" effect on P(X > Y):

* ">": *supported* when separated in that direction; *contradicted* when separated the other way;
  *no large gain* when not separated and the CI's upper end is below LARGE (the seeds rule out a large
  gain, not a small one); otherwise *cannot tell*.
* "≈": *supported* when not separated and the CI lies within (1 − LARGE, LARGE); *not supported*
  when separated; otherwise *cannot tell*. Where the seeds are too few for any CI to fit inside
  (``stats.equivalence_possible``), the table says so, with the seeds that "alike" would need.
* "≤": *contradicted* when X is separated as better; *supported* when the CI's upper end is below
  LARGE; otherwise *cannot tell*.
* spread: *supported* when a Kruskal–Wallis test over the configurations gives p < 0.05;
  otherwise *cannot tell* (no test here shows the absence of a spread).

An outcome that flips when a CI end or the Holm p moves by twice its Monte-Carlo error (bootstrap and
permutation resampling: ``stats.PairStats``) is *borderline* and counts as *cannot tell*.

A claim (``verdict``) combines its checks by its own ``rule``, as the paper states it, in three-valued
logic: a check holds (on every pair it expands to and every measure) or fails (supported / contradicted,
not supported, no large gain) or is open (cannot tell, borderline); ``All``: holds when every part holds,
fails when one fails; ``Any``: holds when one part holds, fails when every part fails; otherwise
*cannot tell at this budget*. Where every configuration stays below ``tables.NOTHING_LEARNED_BELOW``,
or the sweep was not run, the claim cannot be told either. For each open check the table gives the
seeds per arm that would decide it (80 % power at the observed effect and its Holm level:
``stats.noether_seeds``; for "≈" ``stats.equivalence_seeds``) and their core-hours at the runs' own
core time (``load.core_s``: ``cpu_time_s``, else ``time_s``).

A claim with a plan (``python -m analysis.decide``: fresh seeds in looks, its own α) is decided with it
(``with_plans``): each check the plan has stopped (``Claim.plan_checks`` maps the plan's checks to the
claim's) takes the plan's outcomes in place of the sweep's, and the rule combines them with the sweep's
other checks; a check the plan still takes seeds for keeps the sweep's outcome. The claims table's last
column says where each plan stands.

The Markdown goes between the ``<!-- claims:begin -->`` / ``<!-- claims:end -->`` markers of
``--readme`` (or to stdout), with one forest plot per claim beside it (``claims/<claim>.png``), so
every number in it is regenerated from the committed data. The same step writes the plans of
``python -m analysis.decide`` (``--plans``, their ``looks.json`` under the data folders) between the
``looks`` and ``plans`` markers: each plan's checks at their latest look, and where each plan stands
(``plan_tables``, read and checked by ``looks``); a bad ``looks.json`` is refused before the claims run.
"""

from __future__ import annotations

import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from scipy import stats as sps

from cher_sweep import metrics as M
from cher_sweep.cli import ArgumentParser

from . import answer, effects, looks, plan_tables, render, stats, tables
from .claim_list import (AUTHORS, B5_SWITCHES, CHER, CLAIMS, CURRICULUM, DDPG, FIXED, HAND, HER, HEREBP,  # noqa: F401
                         Check, Claim, Expect, Measure, Pick, claims_covered, pick)
from .curves import ConfigCurve
from .load import AnalysisError, core_s, load_sweeps
from .verdicts import (ALPHA, FAILED, FAILS, HOLDS, LARGE, OPEN, All, Any_, Rule, check_outcome,  # noqa: F401 (FAILED: claims' API)
                       combine, evaluate, large_effect_ruled_out, said, truth)

BEGIN, END = "<!-- claims:begin -->", "<!-- claims:end -->"
@dataclass
class Outcome:
    claim: Claim
    measure: str
    x: str
    y: str
    expect: str
    result: str  # supported | contradicted | not supported | no large gain | cannot tell | borderline (…)
    numbers: str
    check: int = 0  # index in claim.checks
    p_improve: float = math.nan
    lo: float = math.nan
    hi: float = math.nan
    p_holm: float = math.nan
    separated: bool = False
    needs: str = ""  # the seeds an open check would need, and their cost
    # the two-sample shift of X over Y in success-rate units and its 95 % CI (``effects.shift``)
    shift: tuple[float, float, float] = (math.nan, math.nan, math.nan)


@dataclass
class Decided:
    claim: Claim
    verdict: str
    why: str
    ran: str = ""
    outcomes: list[Outcome] = field(default_factory=list)
    # the outcomes the verdict was combined from, where a plan replaced some of ``outcomes`` (with_plans)
    combined: tuple[str, ...] | None = None
    # per claim check a plan decided (with_plans): the plan's name and its check × measure states
    from_plans: dict[int, list[tuple[str, looks.CheckState]]] = field(default_factory=dict)

    def said(self) -> str:
        """The verdict in a reader's words (``verdicts.said``)."""
        results = self.combined if self.combined is not None else tuple(o.result for o in self.outcomes)
        return said(self.verdict, results)


def _outcome(expect: str, p: float, lo: float, hi: float, p_holm: float, alpha: float = ALPHA) -> str:
    separated = (lo > 0.5 or hi < 0.5) and p_holm < alpha
    return check_outcome(expect, separated, p > 0.5, bool(large_effect_ruled_out(expect, lo, hi)))


def outcome(expect: str, t: stats.PairTest, alpha: float = ALPHA) -> str:
    """The check's outcome; "borderline (a / b)" where moving a CI end or the Holm p by twice its
    Monte-Carlo error gives another one."""
    base = _outcome(expect, t.p_improve, t.lo, t.hi, t.p_holm, alpha)
    seen = {base}
    for dl in (-2, 0, 2):
        for dh in (-2, 0, 2):
            for dp in (-2, 0, 2):
                seen.add(_outcome(expect, t.p_improve, t.lo + dl * t.lo_mcse, t.hi + dh * t.hi_mcse,
                                  t.p_holm + dp * t.p_holm_mcse, alpha))
    if len(seen) > 1:  # in a fixed order, so the label does not depend on which side the seed fell
        order = ("supported", "contradicted", "not supported", "no large gain", "cannot tell")
        return f"borderline ({' / '.join(sorted(seen, key=order.index))})"
    return base


def verdict(claim: Claim, outcomes: Sequence[Outcome]) -> str:
    """The claim's verdict from its checks' outcomes by ``claim.the_rule``; a check expanding to several
    pairs or measures holds only on all of them."""
    per_check = {i: combine("all", [truth(o.result) for o in outcomes if o.check == i])
                 for i in range(len(claim.checks))}
    return evaluate(claim.the_rule, per_check)


def _check_words(claim: Claim, i: int) -> str:
    ch = claim.checks[i]
    if ch.expect == "spread":
        return "spread"
    return f"check {i + 1} ({ch.expect})"


def rule_text(claim: Claim, r: "Rule | int | None" = None) -> str:
    """"all of: spread, any of: check 2 (>), …"."""
    r = claim.the_rule if r is None else r
    if isinstance(r, int):
        return _check_words(claim, r)
    inner = ", ".join(rule_text(claim, p) for p in r.parts)
    return f"{r.op} of ({inner})" if len(r.parts) > 1 else inner


def what_ran(results, sweep: str, env: str, curves: Sequence[ConfigCurve]) -> str:
    """env, budget, seeds, backend and variant, from the runs' own provenance."""
    s = results.sweep(sweep)
    cfgs = [cfg for p in s.provenance.values() for cfg in (p.get("train_configs") or {}).values()
            if isinstance(cfg, dict) and cfg.get("env") == env]
    if not cfgs:
        return env
    c = cfgs[0]
    seeds = "/".join(map(str, sorted({len(cu.runs) for cu in curves})))
    variants = sorted({str((cfg.get("cher") or {}).get("variant")) for cfg in cfgs if cfg.get("method") == "cher"})
    budget = ("epochs", "cycles", "workers", "rollouts_per_worker", "batches", "batch_size", "test_rollouts",
              "env_backend")
    if not all(k in c for k in budget):  # a record without the budget: say what is known
        return f"{env}, {c.get('scale', '?')} scale; {seeds} seeds per configuration"
    tests = c["test_rollouts"] * c["workers"] * c["rollouts_per_worker"]
    return (f"{env}, {c['scale']} scale: {c['epochs']} epochs × {c['cycles']} cycles × {c['workers']} worker(s) × "
            f"{c['rollouts_per_worker']} rollouts, {c['batches']} batches of {c['batch_size']}, {tests} test "
            f"episodes per epoch; {seeds} seeds per configuration; {c['env_backend']} backend"
            + (f"; CHER variant {', '.join(variants)}" if variants else ""))


def _row(pw: pd.DataFrame, env: str, measure: str, x: str, y: str) -> tuple[stats.PairTest, bool]:
    """The sweep's test of (x, y) as a PairTest oriented X against Y, and whether the sweep lists it as (y, x)."""
    d = pw[(pw["env"] == env) & (pw["measure"] == measure)]
    for flip, (a, b) in ((False, (x, y)), (True, (y, x))):
        hit = d[(d["x"] == a) & (d["y"] == b)]
        if len(hit):
            r = hit.iloc[0]
            p, lo, hi, lo_se, hi_se = (float(r[k]) for k in ("p_improve", "lo", "hi", "lo_mcse", "hi_mcse"))
            if flip:  # P(Y > X) = 1 − P(X > Y), ties counting ½ either way; the CI turns over with it
                p, lo, hi, lo_se, hi_se = 1 - p, 1 - hi, 1 - lo, hi_se, lo_se
            return stats.PairTest(x, y, int(r["n_y" if flip else "n_x"]), int(r["n_x" if flip else "n_y"]), p, lo,
                                  hi, float(r["mann_whitney_p"]), str(r["p_method"]), float(r["p_holm"]),
                                  bool(r["separated"]), lo_se, hi_se, float(r["p_holm_mcse"]),
                                  float(r["holm_level"]), int(r["family_size"])), flip
    raise AnalysisError(f"{x} vs {y} ({env}, {measure}) is not among the sweep's tests, which are each configuration "
                        f"against its references (tables.references)")


def _needs(expect: str, t: stats.PairTest, result: str, x: ConfigCurve, y: ConfigCurve) -> str:
    """What an open check would need: the seeds per arm and their core-hours."""
    if expect == "≈":
        if result == "not supported":  # separated: decided, whatever more seeds would add
            return ""
        n = stats.equivalence_seeds(t.p_improve, 0.5 - (1 - LARGE))
        alike = (f"alike needs ≈ {int(n)} seeds per arm (≈ {render.hours_words(tables.core_hours_for(x, y, n))} "
                 f"more core-hours)" if math.isfinite(n) else
                 "the observed P is outside (0.29, 0.71): more seeds would not show them alike")
        if not stats.equivalence_possible(t.n_x, t.n_y, 0.5 - (1 - LARGE)):
            return (f"{t.n_x} vs {t.n_y} seeds are too few for alike (any CI is wider than (0.29, 0.71)): it can "
                    f"only be not supported or cannot tell; {alike}")
        return alike if result == "cannot tell" or result.startswith("borderline") else ""
    if result == "cannot tell" or result.startswith("borderline"):
        n = stats.noether_seeds(t.p_improve, t.holm_level)
        return render.seeds_words(n, tables.core_hours_for(x, y, n))
    return ""


def _fmt_numbers(t: stats.PairTest) -> str:
    return (f"P(X > Y) = {t.p_improve:.2f} [{t.lo:.2f}, {t.hi:.2f}], Holm p = {t.p_holm:.3f} over {t.family_size} "
            f"({t.n_x} vs {t.n_y} seeds)")


def decide_claim(claim: Claim, results, sweep_tests: dict[str, tuple[list, pd.DataFrame]]) -> Decided:
    names = {s.name for s in results.sweeps}
    if claim.sweep not in names:
        return Decided(claim, OPEN, f"not run: {claim.not_run or 'no data'}")
    curves, pw = sweep_tests[claim.sweep]
    cs = [c for c in curves if c.env == claim.env and c.runs.shape[1]]
    if not cs:
        return Decided(claim, OPEN, f"no runs of {claim.env} in {claim.sweep}")
    ran = what_ran(results, claim.sweep, claim.env, cs)
    flat = [line for sw, env, line in tables.nothing_learned(cs) if sw == claim.sweep and env == claim.env]
    if flat:
        return Decided(claim, OPEN, flat[0], ran)
    out: list[Outcome] = []
    for measure in claim.measures:
        what = plan_tables.measure_word(measure)
        for i, ch in enumerate(claim.checks):
            xs = ch.x.select(cs)
            if ch.expect == "spread":
                ep = int(min(c.epochs[-1] for c in xs))
                vals = [c.measure_at(measure, ep) for c in xs]
                p = float(sps.kruskal(*vals).pvalue) if len({float(v) for a in vals for v in a}) > 1 else 1.0
                meds = ", ".join(f"{c.label.split(' ', 1)[-1]}: {np.median(v):.2f}" for c, v in zip(xs, vals))
                out.append(Outcome(claim, what, f"{len(xs)} configurations", "", "spread",
                                   "supported" if p < ALPHA else "cannot tell",
                                   f"Kruskal–Wallis p = {p:.3g}; medians {meds}", i))
                continue
            ys = ch.y.select(cs) if ch.y is not None else []
            if len(ys) != 1 or not xs:
                raise AnalysisError(f"{claim.sweep}: {claim.figure}: a check picks {len(xs)} X and {len(ys)} Y "
                                    f"configurations (Y must be one); labels here: {', '.join(c.label for c in cs)}")
            for x in xs:
                t, _ = _row(pw, claim.env, measure, x.label, ys[0].label)
                res = outcome(ch.expect, t)
                ep = int(min(x.epochs[-1], ys[0].epochs[-1]))
                shift = effects.shift(x.measure_at(measure, ep), ys[0].measure_at(measure, ep), sps.norm.ppf(0.975))
                out.append(Outcome(claim, what, x.label, ys[0].label, ch.expect, res, _fmt_numbers(t), i,
                                   t.p_improve, t.lo, t.hi, t.p_holm, t.separated, _needs(ch.expect, t, res, x, ys[0]),
                                   shift))
    rs = [o.result for o in out]
    kinds = ("supported", "contradicted", "not supported", "no large gain", "cannot tell")
    counts = [f"{rs.count(r)} {r}" for r in kinds if rs.count(r)]
    n_border = sum(r.startswith("borderline") for r in rs)
    counts += [f"{n_border} borderline"] if n_border else []
    return Decided(claim, verdict(claim, out), f"{rule_text(claim)}; {len(out)} outcomes: {', '.join(counts)}", ran, out)


def with_plans(decided: Sequence[Decided], plans: Sequence[looks.PlanState]) -> list[Decided]:
    """Each claim decided with its plans: a check that a plan of the claim has stopped (``plan_checks``)
    takes the plan's outcomes, one per measure, in place of the sweep's; the claim's rule then combines
    them with the sweep's other checks. A check the plan still takes seeds for keeps the sweep's."""
    out = []
    for d in decided:
        at = dict(d.claim.plan_checks)
        taken: dict[int, list[tuple[str, looks.CheckState]]] = {}
        still_open: set[int] = set()
        for s in plans:
            if s.plan.claim != d.claim.figure:
                continue
            for c in s.checks:
                i = at.get(c.check.label())
                if i is not None:
                    taken.setdefault(i, []).append((s.plan.name, c))
                    if c.stop == "open":
                        still_open.add(i)
        # a claim check that several plan checks decide (B5: one per switch) is taken once all have stopped
        taken = {i: cs for i, cs in taken.items() if i not in still_open}
        if not taken:
            out.append(d)
            continue
        kept = [o for o in d.outcomes if o.check not in taken]
        planned = [Outcome(d.claim, plan_tables.measure_word(c.measure), c.check.x, c.check.y, c.check.expect,
                           c.outcome, f"plan {name}", i) for i, cs in taken.items() for name, c in cs]
        words = "; ".join(f"{_check_words(d.claim, i)} from its plan {cs[0][0]}: "
                          + ", ".join(f"{c.outcome} ({plan_tables.measure_word(c.measure)})" for _, c in cs)
                          for i, cs in sorted(taken.items()))
        why, ran = d.why, d.ran
        if not d.outcomes and why.startswith("not run"):  # no sweep of the claim: its plan's runs alone
            names = sorted({name for cs in taken.values() for name, _ in cs})
            why, ran = f"{rule_text(d.claim)}; no sweep of it here", f"the runs of its plan ({', '.join(names)})"
        out.append(Decided(d.claim, verdict(d.claim, kept + planned), f"{why}; with {words}", ran, d.outcomes,
                           tuple(o.result for o in kept + planned), taken))
    return out


def core_hours(results) -> list[tuple[str, int, int, float]]:
    """Per sweep: trials, runs and core-hours of training (each run's last ``load.core_s``: its learner's
    CPU time, or its wall time on one CPU where it predates that; Ray's start-up and checkpoint writes
    between epochs are not in it)."""
    df = results.frame
    out = []
    for s in results.sweeps:
        d = df[df["sweep"] == s.name]
        last = core_s(d).groupby([d["trial_dir"], d["seed"]]).max()
        out.append((s.name, int(d["trial_dir"].nunique()), len(last), M.core_hours(last.sum())))
    return out


def decide_results(results, reps: int = stats.BOOT_RESAMPLES, claims: Sequence[Claim] = CLAIMS,
                   seed: int = 0) -> list[Decided]:
    """Each claim on its sweep's own tests (``tables.pairwise`` with the same seed and resamples as
    ``python -m analysis``), computed once per sweep."""
    from .report import sweep_curves

    wanted = {c.sweep for c in claims}
    tests = {}
    for s in results.sweeps:
        if s.name in wanted:
            cs = sweep_curves(results, s)
            tests[s.name] = (cs, tables.pairwise(cs, seed, reps=reps, alpha=ALPHA)[0])
    return [decide_claim(c, results, tests) for c in claims]


def slug(claim: Claim) -> str:
    """"Fig. 2a" → "fig_2a": the forest plot's file name."""
    return re.sub(r"[^a-z0-9]+", "_", claim.figure.lower()).strip("_")


FOREST_DIR = "claims"


def pending(d: Decided, plans: Sequence[looks.PlanState]) -> list[str]:
    """The claim's plans that still take seeds for one of its checks."""
    at = dict(d.claim.plan_checks)
    return [s.plan.name for s in plans if s.plan.claim == d.claim.figure
            and any(c.stop == "open" and c.check.label() in at for c in s.checks)]


def verdict_cell(d: Decided, plans: Sequence[looks.PlanState]) -> str:
    # "cannot tell at this budget" says the seeds run could not decide it: not so while a plan adds seeds
    if d.verdict == OPEN and (names := pending(d, plans)):
        return f"**cannot tell yet**: its plan {', '.join(f'`{n}`' for n in names)} takes seeds"
    return f"**{d.said()}**"


def markdown(decided: Sequence[Decided], results=None, plans: Sequence[looks.PlanState] = (),
             plan_hours: Sequence[tuple[str, int, float]] = ()) -> str:
    """The claims table (a column per claim for the plans that decide it with seeds in looks, when
    ``plans`` are given), the per-check outcomes, the forest plots' links and the core-hours of every
    sweep and plan (``plan_hours``: ``answer.plan_hours``), with their total."""
    by_claim: dict[str, list[looks.PlanState]] = {}
    for s in plans:
        by_claim.setdefault(s.plan.claim, []).append(s)
    head, rule = "| claim | what we ran | verdict | rule; why |", "|---|---|---|---|"
    if plans:
        head, rule = head + " its plan, seeds in looks |", rule + "---|"
    rows = [head, rule]
    for d in decided:
        row = f"| {d.claim.figure}: {d.claim.text} | {d.ran or '—'} | {verdict_cell(d, by_claim.get(d.claim.figure, []))} " \
              f"| {d.why} |"
        if plans:
            cells = [plan_tables.claim_cell(s, s.plan.claim in claims_covered(s.plan))
                     for s in by_claim.get(d.claim.figure, [])]
            row += f" {'; '.join(cells) or '—'} |"
        rows.append(row)
    rows += ["", "| claim | measure | X | Y | expected | P(X > Y) [95 % CI], Holm p | outcome | to decide it |",
             "|---|---|---|---|---|---|---|---|"]
    for d in decided:
        for o in d.outcomes:
            rows.append(f"| {d.claim.figure} | {o.measure} | {o.x} | {o.y or '—'} | {o.expect} | {o.numbers} | "
                        f"{o.result} | {o.needs or '—'} |")
    plotted = [d for d in decided if d.from_plans or any(o.expect != "spread" for o in d.outcomes)]
    if plotted:
        rows += ["", "Forest plots (X − Y in success-rate units per check and measure: a plan's with its repeated "
                 "CI, a sweep's exploratory with its 95 % CI): "
                 + ", ".join(f"[{d.claim.figure}]({FOREST_DIR}/{slug(d.claim)}.png)" for d in plotted) + "."]
    if results is not None:
        sweeps = core_hours(results)
        rows += ["", "| sweep or plan | trials | runs | core-hours of training |", "|---|---|---|---|"]
        rows += [f"| {name} | {t} | {r} | {h:.2f} |" for name, t, r, h in sweeps]
        rows += [f"| plan `{name}` (its looks) | {r} | {r} | {h:.2f} |" for name, r, h in plan_hours]
        total_r = sum(r for _, _, r, _ in sweeps) + sum(r for _, r, _ in plan_hours)
        total_h = sum(h for *_, h in sweeps) + sum(h for *_, h in plan_hours)
        rows.append(f"| **total** | | {total_r} | {total_h:.2f} |")
    return "\n".join(rows) + "\n"


def splice(readme: str, block: str, markers: tuple[str, str] = (BEGIN, END)) -> str:
    """``readme`` with the text between ``markers`` (the claims markers by default) replaced by ``block``."""
    begin, end = markers
    pat = re.compile(re.escape(begin) + r".*?" + re.escape(end), re.S)
    if not pat.search(readme):
        raise AnalysisError(f"no {begin} … {end} markers to write between")
    return pat.sub(lambda _: f"{begin}\n{block}{end}", readme)


def _splice_into(path: Path, text: str, block: str, markers: tuple[str, str]) -> str:
    """``splice``, its error naming the README."""
    try:
        return splice(text, block, markers)
    except AnalysisError as e:
        raise AnalysisError(f"--readme {path}: {e}") from None


def plan_states(plans_dir: Path | None, data: Sequence[str]) -> list[looks.PlanState]:
    """Every plan in ``plans_dir`` with its looks, in the claims' order; none when there is no plans folder."""
    if plans_dir is None or not plans_dir.is_dir():
        return []
    return plan_tables.ordered(looks.load_plans(plans_dir, data), [c.figure for c in CLAIMS])


def plan_blocks(states: Sequence[looks.PlanState], base: Path) -> list[tuple[tuple[str, str], str]]:
    """The plans' two tables (``plan_tables``) with their markers; none without plans."""
    if not states:
        return []
    return [(plan_tables.LOOKS_MARKERS, plan_tables.looks_markdown(states)),
            (plan_tables.PLANS_MARKERS, plan_tables.plans_markdown(states, base))]


def readme_blocks(decided: Sequence[Decided], results, states: Sequence[looks.PlanState], data: Path,
                  base: Path) -> tuple[list[tuple[tuple[str, str], str]], list[answer.Row]]:
    """The README's first screen (``answer``) and the claims block, with their markers, and the first
    screen's rows, from the claims decided with their plans (``with_plans``); ``data``: the plans' data
    folder; ``base``: the README's."""
    figures = {d.claim.figure: slug(d.claim) for d in decided}
    rows = answer.rows(decided, states, results, data, figures, reports=base)
    return [(answer.MARKERS, answer.markdown(rows)),
            ((BEGIN, END), markdown(decided, results, states, answer.plan_hours(states, data)))], rows


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m analysis.claims", description=__doc__.splitlines()[0])
    p.add_argument("data", nargs="+", help="exported sweep folders, or a folder of them (reports/data)")
    p.add_argument("--readme", default=None, help="write between the claims markers of this file (else stdout)")
    p.add_argument("--bootstrap", type=int, default=stats.BOOT_RESAMPLES,
                   help=f"bootstrap resamples per pair (default {stats.BOOT_RESAMPLES}, as python -m analysis)")
    p.add_argument("--seed", type=int, default=0, help="the seed every pair's draws derive from (default 0)")
    p.add_argument("--plans", default=None, help="the plans of python -m analysis.decide, their looks.json under "
                   "DATA/<plan>/ (default: plans/ beside --readme, else reports/plans)")
    a = p.parse_args(argv)
    if a.bootstrap < 100:
        print(f"error: --bootstrap: got {a.bootstrap}; allowed: an integer ≥ 100", file=sys.stderr)
        return 2
    path = Path(a.readme) if a.readme is not None else None
    try:
        # read first: a README that is not there fails in one line before minutes of bootstrap, not after
        text = path.read_text() if path is not None else ""
    except OSError as e:
        print(f"error: --readme {path}: {e.strerror or e}; allowed: an existing file with the answer and claims "
              "markers (reports/README.md), or no --readme to print the blocks", file=sys.stderr)
        return 2
    try:
        base = path.parent if path is not None else Path(".")
        plans_dir = Path(a.plans) if a.plans is not None else base / "plans" if a.readme else Path("reports/plans")
        states = plan_states(plans_dir, a.data)  # first: a bad looks.json is refused before the long part
        blocks = plan_blocks(states, base)
        if path is not None:
            for markers in [answer.MARKERS, (BEGIN, END), *(m for m, _ in blocks)]:
                _splice_into(path, text, "", markers)  # each marker pair there, before the long part
        results = load_sweeps(a.data)
        decided = with_plans(decide_results(results, a.bootstrap, seed=a.seed), states)
        mine, rows = readme_blocks(decided, results, states, Path(a.data[0]), base)
        if path is None:
            print("\n".join(b for _, b in [*mine, *blocks]), end="")
            return 0
        for markers, b in [*mine, *blocks]:
            text = _splice_into(path, text, b, markers)
        path.write_text(text)
        for f in [*answer.write_claim_plots(rows, path.parent / FOREST_DIR),
                  answer.overview(rows, path.parent / FOREST_DIR / "overview.png")]:
            print(f"wrote: {f}", file=sys.stderr)
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(f"wrote: {a.readme}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
