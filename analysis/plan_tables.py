"""The plans' two README tables (``python -m analysis.claims``): each plan's checks at their latest look
beside the claims, and where each plan stands. Generated from the plan files and their ``looks.json``
(``analysis.looks``), so no plan's state in ``reports/README.md`` is typed by hand."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Iterator, Sequence

from .looks import CheckState, PlanCheck, PlanState, seed_ranges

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
    if c.paired:
        return f"X − Y {c.diff:+.3f} [{c.lo:+.3f}, {c.hi:+.3f}]; X better at {c.p_improve:.0%} of seeds"
    return f"P(X > Y) {c.p_improve:.2f} [{c.lo:.2f}, {c.hi:.2f}]"


def _link(path: Path, base: Path) -> str:
    return Path(os.path.relpath(path.resolve(), base.resolve())).as_posix()


def _first_look(s: PlanState) -> str:
    """What look 1 takes, from the plan file: its seeds per arm, and the runs the plan lists as existing
    (counted where they trained every epoch: ``cher_sweep.decide --dry-run`` says which it trains)."""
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
    if not s.looks:
        return _first_look(s)
    parts = []
    for ch, stop, at in _per_check(s, _stop):
        n = f"{at.n_x} pairs" if at.paired else f"{at.n_x} vs {at.n_y} seeds"
        seeds = f"{n}, {seed_ranges(at.seeds)}" if at.looks else "no seeds yet"
        parts.append(f"{ch.label()} {stop} ({seeds})")
    verdict = s.verdict()
    out = f"look {s.looks} of at most {s.plan.max_looks} taken: {'; '.join(parts)}; " + (
        "verdict so far: open" if verdict == "open" else f"verdict: {verdict}")
    decision = base / s.plan.name / "decision.md"
    if decision.is_file():
        out += f", see [`{s.plan.name}/decision.md`]({_link(decision, base)})"
    return out


def claim_cell(s: PlanState) -> str:
    """A plan's answer in one cell of the claims table: its verdict (or "open") at its latest look, and
    per check its outcome, where it stopped and the seeds per arm it used; at the last look, what the
    whole plan still could not decide."""
    if not s.looks:
        return f"`{s.plan.name}`: no look yet"
    verdict = s.verdict()
    parts = [f"{ch.label()} {out} ({at.n_x} vs {at.n_y} seeds)" if at.looks else f"{ch.label()} {out}"
             for ch, out, at in _per_check(s, lambda c: _said(c.outcome, c.stop_look))]
    head = "open" if verdict == "open" else f"**{verdict}**"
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
