"""python -m analysis.decide PLAN.yaml — decide a claim with seeds added in looks.

A plan (``reports/plans/<plan>.yaml``, committed before its first look; ``analysis.plan_file``, its specs
loaded by ``analysis.plan_specs``) names the claim, its checks, the measures, α, the seed list, and per
arm the single-configuration spec it runs and the runs that existed before the plan. Each look trains,
for every arm of a still-open check, the plan's next seeds that no source holds finished yet
(``analysis.plan_train``: one ``cher_sweep.run`` subprocess per arm, one after another or side by side
with ``--arms-at-once``), exports them to ``<data>/<plan>/look<k>/`` (``analysis.plan_runs``), tests the
look (``analysis.sequential.unpaired_look``, or ``analysis.paired_look`` for a plan paired by seed),
appends it to ``<data>/<plan>/looks.json`` (``analysis.looks``) and writes
``<reports>/<plan>/decision.md`` (``analysis.plan_tables``). A paired plan's claim whose arms have
finished the look is tested and recorded before the rest (looks.json's ``early``). A session can stop
in the middle of a look: the same command continues it, and a finished trial is never trained again.
The plan's SHA-256 and its arms' specs are pinned before look 1 trains; a plan or arm edited afterwards
is refused, and every recorded look is tested again from its runs before the next (``replay``).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any, Sequence

from cher_sweep.cli import ArgumentParser, folder_refusal
from cher_sweep.schema import ConfigError

from .claim_list import claims_covered
from .load import AnalysisError
from .looks import PlanChanged, looks_path, read_looks, targets, write_looks
from .paired_design import deciding_words, floor_words, least_seeds
from .paired_look import claim_needs, early_families, paired_look
from .plan_file import Arm, Plan, PlanError, PlanFile, seed_ranges
from .plan_runs import RunValue, arm_runs, counted_frame, export_look
from .plan_specs import decidable, distinct_arms, load_plan
from .plan_tables import decision_markdown
from .plan_train import INTERRUPTED, cost_words, export_finished, train_look
from .sequential import unpaired_look

# --------------------------------------------------------------------------------------
# the state: looks.json, read by analysis.looks and replayed from its runs


def read_state(plan: Plan, data: Path) -> dict[str, Any] | None:
    """The plan's looks.json (None before its first record), read by ``analysis.looks.read_looks`` (the
    same reader as the README's, with the arms pinned), then every look replayed from its runs."""
    p = looks_path(plan, data)
    if not p.exists():
        return None
    try:
        state = read_looks(p, plan)
    except PlanChanged as e:
        raise e.as_plan_error() from None
    except PlanError:
        raise
    except AnalysisError as e:
        raise PlanError("(state)", str(p), f"{e}; move it away", plan.path) from None
    replay(plan, state, data, p)
    return state


def test_look(plan: PlanFile, looks: Sequence[dict[str, Any]], k: int, per_check: dict[int, int],
              runs: dict[str, dict[int, RunValue]], families: Sequence[int] | None = None) -> dict[str, Any]:
    """Look ``k``'s record, after ``looks``: the runs it counts per arm, one record per hypothesis by the
    plan's test (paired by seed, or not), and the runs that diverged (counted at ``DIVERGED_VALUE``;
    decision.md names them). ``families``: a paired plan's claims tested early (looks.json's ``early``),
    named in the record; the other claims' hypotheses are carried untested."""
    if families is None:
        hyps = (paired_look if plan.paired else unpaired_look)(plan, looks, k, per_check, runs)
    else:
        hyps = paired_look(plan, looks, k, per_check, runs, families=families)
    look = {"look": k, "runs": {a: sorted(r) for a, r in runs.items()}, "hypotheses": hyps}
    if families is not None:
        figures = [f.figure for f in plan.the_claims()]
        look = {"look": k, "families": [figures[f] for f in sorted(families)], **look}
    gone = {a: sorted(s for s, r in rs.items() if r.diverged) for a, rs in runs.items()}
    if gone := {a: s for a, s in gone.items() if s}:
        look["diverged"] = gone
    return look


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)
    return a == b


def _first_diff(rec: dict[str, Any], want: dict[str, Any]) -> str | None:
    """The first key (sorted) whose value differs between two hypothesis records; None: they agree."""
    return next((key for key in sorted(set(rec) | set(want)) if not _same(rec.get(key), want.get(key))), None)


def replay(plan: Plan, state: dict[str, Any], data: Path, path: Path) -> None:
    """Each recorded look, tested again from the runs it lists (found where the plan keeps them: its
    sources and its looks' exports): a record that the runs do not give, however consistent in itself (a
    forged "separated"), is refused. The test is deterministic, so decide's own records replay exactly."""
    replayed: dict[str, Any] = {"looks": []}
    early = [state["early"]] if "early" in state else []
    figures = [f.figure for f in plan.the_claims()]
    for j, look in enumerate(state["looks"] + early):
        k, where = j + 1, f"looks[{j}]" if j < len(state["looks"]) else "early"
        _, per_check, _ = targets(plan, replayed["looks"])
        families = [figures.index(f) for f in look["families"]] if "families" in look else None
        runs = {}
        for arm in plan.arms:
            have = arm_runs(plan, arm, data, k)
            if lacking := [s for s in look["runs"].get(arm.name, []) if s not in have]:
                raise PlanError("(state)", str(path), f"{where} counted {arm.name} seeds {seed_ranges(lacking)}, "
                                "which no source of the plan holds finished; restore the data, or move it away",
                                plan.path)
            runs[arm.name] = {s: have[s] for s in look["runs"].get(arm.name, [])}
        try:
            again = test_look(plan, replayed["looks"], k, per_check, runs, families)["hypotheses"]
        except ConfigError as e:
            raise PlanError("(state)", str(path), f"{where} cannot be tested again from its runs ({e}); move it "
                            "away", plan.path) from None
        for h, (rec, want) in enumerate(zip(look["hypotheses"], again)):
            if diff := _first_diff(rec, want):
                raise PlanError("(state)", str(path), f"{where}.hypotheses[{h}].{diff} = {rec.get(diff)!r}, but its "
                                f"runs give {want.get(diff)!r}: not a record decide wrote; move it away", plan.path)
        replayed["looks"].append(look)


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
    p = ArgumentParser(prog="python -m analysis.decide", description=__doc__.splitlines()[0])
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
    p.add_argument("--export-every", type=float, default=300.0, metavar="SECONDS", help="while a look trains, "
                   "export its finished trials to --data this often (default 300; 0: at the look's end only)")
    p.add_argument("--no-train", action="store_true", help="test and record what the runs in --data allow (a "
                   "whole look, or a paired plan's claims whose arms have finished it) and train nothing: for runs "
                   "trained elsewhere and committed")
    return p


def _missing(plan: Plan, per_arm: dict[str, int], runs: dict[str, dict[int, RunValue]]) -> dict[str, list[int]]:
    return {a: [s for s in plan.seeds[:n] if s not in runs[a]] for a, n in per_arm.items()}


def _test_early(plan: Plan, state: dict[str, Any], data: Path, reports: Path, k: int,
                per_check: dict[int, int]) -> None:
    """Test and record (looks.json's ``early``) the claims of a paired plan whose arms have finished look
    ``k``'s pairs in ``data`` while other arms still train it. Each claim is its own Holm family at its own
    α and its test reads only its own checks' runs, so its record is the one the whole look gives it: an
    answer as soon as its runs are in, not when the slowest arm's are. The whole look, recorded at its end,
    holds the same records (``_record_look`` checks)."""
    if not plan.paired:
        return
    runs = {arm.name: arm_runs(plan, arm, data, len(state["looks"])) for arm in plan.arms}
    ready = early_families(plan, per_check, runs)
    figures = [f.figure for f in plan.the_claims()]
    taking = claim_needs(plan, per_check)  # per claim at this look, the arms (and seeds) its checks use
    done = set(state.get("early", {}).get("families", ()))
    if not ready or set(ready) == set(taking) or {figures[f] for f in ready} <= done:
        return  # nothing new; or every claim is ready, and the whole look is recorded instead
    used = {a for f in ready for a in taking[f]}
    try:
        state["early"] = test_look(plan, state["looks"], k, per_check,
                                   {a: r for a, r in runs.items() if a in used}, families=ready)
    except ConfigError as e:
        print(f"warning: look {k}: testing {', '.join(figures[f] for f in ready)} early failed ({e}); the whole "
              "look tests it at its end", file=sys.stderr)
        return
    out = _record(plan, data, reports, state)
    waiting = [figures[f] for f in taking if f not in ready]
    print(f"{plan.name}: look {k}: {', '.join(state['early']['families'])} tested (its arms have finished the "
          f"look; {', '.join(waiting)} still wait for theirs); {out}", file=sys.stderr)


def _early_words(plan: PlanFile, per_check: dict[int, int], missing: dict[str, list[int]]) -> str:
    """"each claim is tested once its arms finish the look (``_test_early``): Fig. 3 after cher, her (10 of
    the look's 25 runs to train); …", for a look that tests more than one claim; "" otherwise."""
    claims = plan.the_claims()
    arms = claim_needs(plan, per_check)
    if len(arms) < 2:
        return ""
    total = sum(map(len, missing.values()))
    return "each claim is tested once its arms finish the look: " + "; ".join(
        f"{claims[f].figure} after {', '.join(u)} "
        f"({sum(len(missing.get(a, ())) for a in u)} of the look's {total} runs to train)" for f, u in sorted(arms.items()))


def _record_look(plan: Plan, data: Path, reports: Path, state: dict[str, Any], look: dict[str, Any]) -> Path:
    """Append the whole look, in place of its early record, whose claims' records it must repeat."""
    early = state.pop("early", None)
    if early is not None:
        figures = [f.figure for f in plan.the_claims()]
        for h, (rec, want, f) in enumerate(zip(early["hypotheses"], look["hypotheses"], plan.families())):
            if figures[f] in early["families"] and (diff := _first_diff(rec, want)):
                raise PlanError("(state)", str(looks_path(plan, data)), f"early.hypotheses[{h}].{diff} = "
                                f"{rec.get(diff)!r}, but the whole look {look['look']} gives {want.get(diff)!r}: the "
                                "runs its claim counted changed since; restore them, or move looks.json away",
                                plan.path)
    state["looks"].append(look)
    return _record(plan, data, reports, state)


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    data, reports = Path(a.data), Path(a.reports)
    try:
        if a.max_looks_now is not None and a.max_looks_now < 1:
            raise ConfigError("--max-looks-now", a.max_looks_now, "allowed: an integer ≥ 1", "command line")
        if not (math.isfinite(a.export_every) and a.export_every >= 0):
            raise ConfigError("--export-every", a.export_every, "allowed: seconds ≥ 0 (0: export at the look's end "
                              "only)", "command line")
        if a.arms_at_once and (a.num_cpus is None or a.num_cpus < 2):
            raise ConfigError("--num-cpus", a.num_cpus, "allowed with --arms-at-once: an integer ≥ 2, the CPUs "
                              "split between the arms trained side by side", "command line")
        # Before anything trains: a look trained for a --data it cannot export to is lost. --dry-run
        # refuses the same folders, so that the command it prices is one that would run.
        outs = [("--reports", a.reports)] + ([] if a.report_only else [("--data", a.data)] + (
            [] if a.no_train else [("--storage", a.storage)]))
        for flag, folder in outs:
            if refusal := folder_refusal(flag, folder):
                print(f"error: {refusal}", file=sys.stderr)
                return 2
        plan = load_plan(a.plan)
        state = read_state(plan, data) or {"plan": plan.path, "plan_sha256": plan.sha256,
                                           "arms": {a.name: a.pin() for a in plan.arms}, "looks": []}
        distinct_arms(plan)
        decidable(plan)
        if not a.report_only:
            _separate(data, Path(a.storage), plan.path)
    except ConfigError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if a.report_only:
        if not looks_path(plan, data).exists():
            print(f"error: {looks_path(plan, data)}: no looks.json yet, so nothing to report; "
                  f"python -m analysis.decide {plan.path} takes the first look", file=sys.stderr)
            return 2
        try:
            print(f"wrote: {write_reports(plan, data, reports, state)}", file=sys.stderr)
        except (ConfigError, AnalysisError) as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        return 0
    taken = 0
    while True:
        k, per_check, per_arm = targets(plan, state["looks"])
        if not per_check:
            print(f"{plan.name}: every check has stopped after {len(state['looks'])} look(s); "
                  f"{reports / plan.name / 'decision.md'}", file=sys.stderr)
            return 0
        if a.max_looks_now is not None and taken >= a.max_looks_now:
            print(f"{plan.name}: stopped after {taken} look(s) (--max-looks-now); continue with: "
                  f"python -m analysis.decide {plan.path}", file=sys.stderr)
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
            if plan.paired:
                print(f"  the first look any data could decide each claim at: {deciding_words(plan)}")
                print(f"  {floor_words(plan)}: " + ", ".join(f"{arm} {n}" for arm, n in least_seeds(plan).items())
                      + " seeds")
                if words := _early_words(plan, per_check, missing):
                    print(f"  {words}")
            for arm_name, seeds in missing.items():
                arm = plan.arm(arm_name)
                have = per_arm[arm_name] - len(seeds)
                if seeds:
                    n = f"{len(seeds)} seed{'s' if len(seeds) > 1 else ''}"
                    print(f"  {arm_name} ({arm.spec}): {have} finished, train {n} ({seed_ranges(seeds)}): "
                          f"{cost_words(plan, arm, seeds, runs[arm_name], data)}")
                else:
                    print(f"  {arm_name} ({arm.spec}): all {have} seeds finished, nothing to train")
            return 0
        if not looks_path(plan, data).exists():
            _record(plan, data, reports, state)  # the plan's hash, before anything of look 1 trains
        try:
            _test_early(plan, state, data, reports, k, per_check)
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        if a.no_train and (left := {n: s for n, s in missing.items() if s}):
            print(f"{plan.name}: look {k} still needs "
                  + "; ".join(f"{n} {seed_ranges(s)}" for n, s in left.items())
                  + f"; nothing trained (--no-train): {reports / plan.name / 'decision.md'}", file=sys.stderr)
            return 0

        def exported(arms: Sequence[Arm]) -> None:
            export_finished(plan, arms, k, a)
            try:
                _test_early(plan, state, data, reports, k, per_check)
            except ConfigError as e:  # the look's end tests it again, and says so
                print(f"warning: look {k}: {e}", file=sys.stderr)

        to_train = [(plan.arm(n), s) for n, s in missing.items() if s]
        if (rc := train_look(plan, to_train, k, a, exported)) in (2, INTERRUPTED):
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
                  + f"; run python -m analysis.decide {plan.path} again to continue (errored trials are retried)",
                  file=sys.stderr)
            return 1
        try:
            look = test_look(plan, state["looks"], k, per_check, runs)
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        try:
            out = _record_look(plan, data, reports, state, look)
        except ConfigError as e:
            print(f"error: {e}", file=sys.stderr)
            return 1
        taken += 1
        print(f"{plan.name}: look {k} recorded; {out}", file=sys.stderr)


def write_figure(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> list[Path]:
    """``<reports>/<plan>/curves.png`` (and .pdf): the test success of the runs the latest look counted,
    median and IQR over their seeds per arm, as the paper draws its figures; none before the first look."""
    df = counted_frame(plan, data, state)
    if df is None:
        return []
    from .curves import config_curves  # noqa: PLC0415 (matplotlib: only when a figure is drawn)
    from .plots import plot_curves  # noqa: PLC0415

    k = len(state["looks"])
    return plot_curves(config_curves(df), reports / plan.name / "curves",
                       title=f"{plan.claim}: the runs of {plan.name} at look {k} (median and IQR over seeds)")


def _record(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> Path:
    """looks.json and the decision.md made from it, together, so that a committed state always has its
    words beside it (from the first record, which holds only the plan's hash, on); from look 1 on, the
    figure of the runs counted too."""
    write_looks(plan, data, state)
    return write_reports(plan, data, reports, state)


def write_reports(plan: Plan, data: Path, reports: Path, state: dict[str, Any]) -> Path:
    """``<reports>/<plan>/decision.md`` from ``state`` and, from look 1 on, its figure (``--report-only``
    alone: looks.json is only read)."""
    out = reports / plan.name / "decision.md"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(decision_markdown(plan, state, claims_covered(plan)))
    for f in write_figure(plan, data, reports, state):
        print(f"wrote: {f}", file=sys.stderr)
    return out


if __name__ == "__main__":
    sys.exit(main())
