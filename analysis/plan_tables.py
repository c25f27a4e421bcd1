"""The plans in Markdown: the two README tables (``python -m analysis.claims``), each plan's checks at their
latest look beside the claims and where each plan stands, and each plan's ``decision.md``
(``python -m analysis.decide``). Generated from the plan files and their ``looks.json`` (``analysis.looks``),
so no plan's state in ``reports/`` is typed by hand."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any, Callable, Collection, Iterator, Sequence

from .effects import ci_text
from .looks import CheckState, PlanState, plan_state
from .paired_design import deciding_words, floor_words
from .plan_file import PlanCheck, PlanFile, seed_ranges
from .verdicts import outcome, said as verdict_said

LOOKS_MARKERS = ("<!-- looks:begin -->", "<!-- looks:end -->")
PLANS_MARKERS = ("<!-- plans:begin -->", "<!-- plans:end -->")


def ordered(states: Sequence[PlanState], figures: Sequence[str]) -> list[PlanState]:
    """In the order of the claims they decide (``figures``), plans of other claims last; by name within."""
    rank = {f: i for i, f in enumerate(figures)}
    return sorted(states, key=lambda s: (rank.get(s.plan.claim, len(rank)), s.plan.name))


def _stop(c: CheckState) -> str:
    return c.stop + (f" at look {c.stop_look}" if c.stop_look else "")


def measure_word(m: str) -> str:
    return "AUC" if m == "auc" else "final"


def looks_markdown(states: Sequence[PlanState]) -> str:
    """Per plan, check and measure: looks taken of its most, seeds per arm, the stop reason, P(X > Y)
    with its repeated CI where it was last tested, the adjusted p at the latest look, the outcome."""
    rows = ["| claim | plan | check | measure | looks | seeds per arm | stop | effect [repeated CI] | adjusted p "
            "| outcome |", "|---|---|---|---|---|---|---|---|---|---|"]
    for s in states:
        for c in s.checks:
            head = f"| {c.family or s.plan.claim} | {s.plan.name} | {c.check.label()} | {measure_word(c.measure)} | " \
                   f"{c.looks} / {c.check.max_looks} |"
            if not c.looks:
                rows.append(f"{head} — | no look yet | — | — | open |")
                continue
            rows.append(f"{head} {_seeds(c)} | {_stop(c)} | {effect(c)} | {c.p_adjusted:.3g} | {c.outcome} |")
    return "\n".join(rows) + "\n"


def _seeds(c: CheckState) -> str:
    n = f"{c.n_x} pairs" if c.paired else f"{c.n_x} vs {c.n_y}"
    return f"{n} (seeds {seed_ranges(c.seeds)})" if c.seeds else n


def effect(c: CheckState) -> str:
    """P(X > Y) with its repeated CI; paired, the median X − Y in success-rate units with its repeated CI
    and the share of seeds X beats Y."""
    if c.check.spread and c.paired:
        return f"range of the arms' medians {c.diff:.3f}"
    if c.paired:
        return f"X − Y {c.diff:+.3f} {ci_text(c.lo, c.hi)}; X better at {c.p_improve:.0%} of seeds"
    return f"P(X > Y) {c.p_improve:.2f} [{c.lo:.2f}, {c.hi:.2f}]"


def _link(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path.resolve(), base.resolve())).as_posix()


def _first_look(s: PlanState) -> str:
    """What look 1 takes, from the plan file: its seeds per arm, and the runs the plan lists as existing
    (counted where they trained every epoch: ``analysis.decide --dry-run`` says which it trains)."""
    by_seeds: dict[tuple[int, ...], list[str]] = {}
    for arm, seeds in s.plan.first_look().items():
        by_seeds.setdefault(seeds, []).append(arm)
    takes = "; ".join(f"{', '.join(arms)} seeds {seed_ranges(seeds)}" for seeds, arms in by_seeds.items())
    existing = [f"{a.name} {seed_ranges(src.seeds)} in `{src.data}`" for a in s.plan.arms for src in a.existing]
    if not existing:
        return f"no look yet: look 1 trains {takes}"
    return (f"no look yet: look 1 takes {takes}; of these it counts, where they finished, the runs the plan lists "
            f"as existing before it ({'; '.join(existing)}) and trains the rest (`--dry-run` lists them)")


def _per_check(s: PlanState, word: Callable[[CheckState], str]) -> Iterator[tuple[PlanCheck, str, CheckState]]:
    """Per check of the plan: the check, ``word`` of its measures' states (said once when every measure
    says the same, else per measure) and the state tested at the most looks."""
    for ch in s.plan.checks:
        cs = [c for c in s.checks if c.check == ch]
        said = [word(c) for c in cs]
        yield ch, (said[0] if len(set(said)) == 1 else
                   ", ".join(f"{measure_word(c.measure)} {w}" for c, w in zip(cs, said))), max(cs, key=lambda c: c.looks)


def _standing(s: PlanState, base: Path) -> str:
    # an open paired plan's floor: what its seeds cost whatever the data (the exact tests' smallest p)
    floor = f"; {floor_words(s.plan)}" if s.plan.paired and s.open else ""
    if not s.looks:
        return _first_look(s) + floor
    parts = []
    # the stop reason alone does not say which way: a "≈" check "separated" both when shown alike and when shown
    # to differ, so the outcome follows it
    for ch, stop, at in _per_check(s, lambda c: _stop(c) + (f": {c.outcome}" if c.stop != "open" else "")):
        n = f"{at.n_x} pairs" if at.paired else f"{at.n_x} vs {at.n_y} seeds"
        seeds = f"{n}, {seed_ranges(at.seeds)}" if at.looks else "no seeds yet"
        parts.append(f"{ch.label()} {stop} ({seeds})")
    verdict = s.verdict()
    out = f"look {s.looks} of at most {s.plan.max_looks} taken: {'; '.join(parts)}; " + (
        "verdict so far: open" if verdict == "open" else f"verdict: {verdict}") + floor
    decision = base / s.plan.name / "decision.md"
    if decision.is_file():
        out += f", see [`{s.plan.name}/decision.md`]({_link(decision, base)})"
    return out


def claim_cell(s: PlanState, whole: bool = False) -> str:
    """A plan's answer in one cell of the claims table: its verdict (or "open") at its latest look, named
    its part's unless the plan covers the ``whole`` claim, and per check its outcome, where it stopped and
    the seeds per arm it used."""
    if not s.looks:
        return f"`{s.plan.name}`: no look yet"
    verdict = s.verdict()
    parts = [f"{ch.label()} {out} ({at.n_x} vs {at.n_y} seeds)" if at.looks else f"{ch.label()} {out}"
             for ch, out, at in _per_check(s, lambda c: _said(c.outcome, c.stop_look))]
    head = "open" if verdict == "open" else f"**{verdict}**" if whole else f"its part: {verdict}"
    return f"`{s.plan.name}`, look {s.looks} of at most {s.plan.max_looks}: {head}; {'; '.join(parts)}"


def _said(outcome: str, stop_look: int | None) -> str:
    return outcome + (f" at look {stop_look}" if stop_look and outcome != "open" else "")


def plans_markdown(states: Sequence[PlanState], base: Path) -> str:
    """One row per plan: its claim, checks and design, seed list, and where it stands. Links are
    relative to ``base`` (the README's folder)."""
    rows = ["| plan | claim | its checks | seeds | where it stands |", "|---|---|---|---|---|"]
    for s in states:
        checks = ", ".join(f"{c.label()} ({c.design()})" for c in s.plan.checks)
        rows.append(f"| [`{s.plan.name}`]({_link(Path(s.plan.path), base)}) | {s.plan.claim} | {checks} | "
                    f"{seed_ranges(s.plan.seeds)} | {_standing(s, base)} |")
    return "\n".join(rows) + "\n"


# --------------------------------------------------------------------------------------
# decision.md


def decision_markdown(plan: PlanFile, state: dict[str, Any], whole: Collection[str] = ()) -> str:
    """``<reports>/<plan>/decision.md``, from the plan and its looks.json (``state``) alone, so that it is
    regenerated byte for byte: per check × measure its latest look, in words, and each claim's verdict where
    the plan covers the whole claim (``whole``: those claims, ``analysis.claims.claims_covered``), else its
    part's."""
    if plan.paired:
        return _paired_markdown(plan, state, whole)
    return _unpaired_markdown(plan, state, plan.claim in whole)


def _unpaired_markdown(plan: PlanFile, state: dict[str, Any], whole: bool = False) -> str:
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
        out = outcome(ch.expect, rec)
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
    # the claim's verdict is written once, in reports/README.md: a plan of part of a claim states its part
    said = f"**Verdict: {verdict}.**" if whole else (
        f"**{plan.claim} (this plan's part of it): {verdict}.** The claim's verdict combines it with the claim's "
        "other checks: `reports/README.md`.")
    lines += ["", *words, "", said, ""]
    if looks:
        lines += [f"The runs counted at look {len(looks)}, per arm (median and IQR over seeds): "
                  "[curves.png](curves.png).", ""]
    if any(r["stop"] == "open" for r in last) or not looks:
        lines.append(f"Continue with: `python -m analysis.decide {path}`")
    else:
        lines.append("Every check has stopped: the plan is done.")
    return "\n".join(lines) + "\n"


def _kinds_words(plan: PlanFile) -> str:
    """How the plan's "≈" and spread checks are tested, where it has any (decision.md's header)."""
    expects = {c.expect for c in plan.checks}
    return ("; a \"≈\" check against ±margin by two one-sided tests" if "≈" in expects else "") + \
        ("; a spread check over k arms is Friedman's test with the seeds as blocks, its p read as the z"
         if "spread" in expects else "")


def _paired_effect(at: dict[str, Any]) -> str:
    """The effect and "X better at" cells of a paired record: the median X − Y [its repeated CI] and the
    share of seeds X beats Y; a spread's: the range of its arms' medians, best and worst, Kendall's W."""
    if "w" in at:
        return (f"medians range {at['diff']:.3f} (best {at['best']}, worst {at['worst']}) | Kendall's W "
                f"{at['w']:.2f}")
    return f"{at['diff']:+.3f} {ci_text(at['lo'], at['hi'])} | {at['p_improve']:.0%}"


def _paired_markdown(plan: PlanFile, state: dict[str, Any], whole: Collection[str] = ()) -> str:
    """``<reports>/<plan>/decision.md`` of a paired plan: per claim (its Holm family) a table of its checks ×
    measures at the latest look they were tested, and the claim's verdict by its rule."""
    looks = state["looks"]
    path = state.get("plan", plan.path)  # as first given: regenerated byte for byte from looks.json
    lines = [f"# {plan.claim}: {plan.name}", "", *([plan.text, ""] if plan.text else []),
             f"Plan `{path}` (SHA-256 `{plan.sha256[:16]}…`), paired by seed: each claim is one family at α = "
             f"{plan.alpha} over its checks × {', '.join(plan.measures)}. Per look, the Wilcoxon signed-rank test "
             "on X − Y per seed (zeros by Pratt; its z from scipy's exact p where n is small) against O'Brien–"
             "Fleming-type α-spending boundaries, Holm with α recycling within the family (Maurer & Bretz 2013); a "
             "\"≤\" check tests X − Y against its margin" + _kinds_words(plan)
             + ". The effect is the Hodges–Lehmann median of X − Y in success-rate units, with its repeated CI at the "
             "level in force. A check stops when separated, when a "
             "\"≤\" check's CI lies above 0, or at its last look.", "",
             f"Looks done: {len(looks)} of at most {plan.max_looks}. The first look any data could decide each "
             "claim at (the exact tests' smallest p against its family's boundary at α over its hypotheses): "
             + deciding_words(plan) + ".", ""]
    early = state.get("early")
    figures = [f.figure for f in plan.the_claims()]
    if early:
        waiting = [f for f in figures if f not in early["families"]]
        lines += [f"Look {early['look']} under way: {', '.join(early['families'])} tested at it already (every arm "
                  f"of its open checks has finished the look's pairs; each claim is its own family, so that test is "
                  f"the one the whole look gives it); {', '.join(waiting)} wait for their arms' runs.", ""]
    fams = plan.families()
    # per hypothesis its records: the looks', then the look under way's where its claim was tested early
    recs = [[lk["hypotheses"][h] for lk in looks]
            + ([early["hypotheses"][h]] if early and figures[fams[h]] in early["families"] else [])
            for h in range(len(plan.hypotheses()))]
    last = [r[-1] for r in recs if r]
    st = plan_state(plan, looks, early)
    verdicts = dict(st.claim_verdicts())
    for j, claim in enumerate(plan.the_claims()):
        lines += [f"## {claim.figure}: {claim.text}", "",
                  "| check | measure | looks | pairs | stop | X − Y [repeated CI] | X better at | z / bound | exact p "
                  "| adjusted p | outcome |", "|---|---|---|---|---|---|---|---|---|---|---|"]
        for h, (i, m) in enumerate(plan.hypotheses()):
            if fams[h] != j:
                continue
            ch = plan.checks[i]
            tested = [r for r in recs[h] if r.get("tested")]
            label = ch.label() + (f" (margin ±{ch.margin_of(m):g})" if ch.expect == "≈" else
                                  f" (margin {ch.margin_of(m):g})" if ch.margin else "")
            if not tested:
                lines.append(f"| {label} | {m} | 0 | — | open | — | — | — | — | — | open |")
                continue
            at, now = tested[-1], recs[h][-1]
            stop = now["stop"] + (f" at look {now['stop_look']}" if now.get("stop_look") else "")
            lines.append(f"| {label} | {m} | {len(tested)} | {at['n_pairs']} (seeds {seed_ranges(at['seeds'])}) | "
                         f"{stop} | {_paired_effect(at)} | "
                         f"{at['z']:.2f} / {at['bound']:.2f} | {at['p_exact']:.3g} | {now['p_adjusted']:.3g} | "
                         f"{outcome(ch.expect, now)} |")
        v = verdicts[claim.figure]
        said = "open: checks still take seeds" if v == "open" else verdict_said(
            v, [c.outcome for c in st.checks if c.family == claim.figure])
        lines += ["", f"**{claim.figure}: {said}.**" if claim.figure in whole else
                  f"**{claim.figure} (this plan's part of it): {said}.**", ""]
    for lk in looks:
        for arm, seeds in (lk.get("diverged") or {}).items():
            lines.append(f"Diverged at look {lk['look']}: {arm} seeds {seed_ranges(seeds)}, counted as 0 on every "
                         "measure (the lowest a success rate can be).")
    if any(lk.get("diverged") for lk in looks):
        lines.append("")
    if any(r["stop"] == "open" for r in last) or not looks:
        lines.append(f"Continue with: `python -m analysis.decide {path}`")
    else:
        lines.append("Every check has stopped: the plan is done.")
    return "\n".join(lines) + "\n"
