"""python -m analysis.decide PLAN.yaml — decide a claim with seeds added in looks.

A plan (``reports/plans/<plan>.yaml``, committed before its first look; ``analysis.plan_file``) names the
claim, its checks, the measures, α, the seed list, and per arm the single-configuration spec it runs and
the runs that existed before the plan. Each look trains, for every arm of a still-open check, the plan's
next seeds that no source holds finished yet — ``python -m cher_sweep.run SPEC --seeds … --storage
<storage>/<plan>/look<k>`` (``--resume`` when that folder is there), a subprocess: analysis never imports
the sweep layer beyond its spec reader — exports them to ``<data>/<plan>/look<k>/``
(``analysis.plan_runs``), tests the look (``analysis.sequential.unpaired_look``, or
``analysis.paired_look`` for a plan paired by seed), appends it to ``<data>/<plan>/looks.json``
(``analysis.looks``) and writes ``<reports>/<plan>/decision.md`` (``analysis.plan_tables``). A session can
stop in the middle of a look: the same command continues it, and a finished trial is never trained
again. A look's arms train one after another, or side by side with ``--arms-at-once`` (``cpu_shares``).
The plan's SHA-256 and its arms' specs are pinned before look 1 trains; a plan or arm edited afterwards
is refused, and every recorded look is tested again from its runs before the next (``replay``).
"""

from __future__ import annotations

import argparse
import hashlib
import math
import subprocess
import sys
import time
from dataclasses import fields
from pathlib import Path
from typing import Any, Sequence

from cher_sweep.config import group_id, group_ids
from cher_sweep.layout import LOCK_FILE, LOOKS_FILE, SWEEP_FILE, TUNER_FILE
from cher_sweep.metrics import core_hours
from cher_sweep.schema import ConfigError
from cher_sweep.sweep.spec import SpecError, load_spec

from .claim_list import claims_covered
from .load import AnalysisError
from .looks import PlanChanged, looks_path, read_looks, targets, write_looks
from .paired_design import deciding_looks, deciding_words, family_checks, floor_words, last_look_gap, least_seeds
from .paired_look import early_families, look_claims, paired_look
from .plan_file import Arm, Plan, PlanError, PlanFile, read_plan, seed_ranges
from .plan_runs import RunValue, arm_runs, counted_frame, export_look, finished_runs, look_dir, mean_trial_s
from .plan_tables import decision_markdown
from .sequential import unpaired_look
from cher_sweep.cli import ArgumentParser

INTERRUPTED = 130  # cher_sweep.run's exit status when a SIGINT stopped its trials where they resume

# --------------------------------------------------------------------------------------
# the plan: analysis.plan_file reads and validates the file; its specs are loaded here


def load_plan(path: str | Path) -> Plan:
    """``analysis.plan_file.read_plan``, and each arm's spec loaded: a spec of one configuration, one sweep
    name per arm. Every mistake is one ``PlanError`` naming the file and the dotted key."""
    pf = read_plan(path)
    _own_runs(pf)
    arms, spec_names = [], {}
    for a in pf.arms:
        key = f"arms.{a.name}.spec"
        try:
            spec = load_spec(a.spec, scale=pf.scale)
        except (ConfigError, SpecError) as e:
            raise PlanError(key, a.spec, f"not a valid spec: {e}", pf.path) from None
        if spec.search is not None or len(spec.points) != 1:
            raise PlanError(key, a.spec, f"allowed: a spec of one configuration (this one has "
                            f"{'a search' if spec.search else f'{len(spec.points)}'}); write one per arm", pf.path)
        if spec.name in spec_names:
            raise PlanError(key, a.spec, f"its sweep name {spec.name!r} is arm {spec_names[spec.name]}'s too; "
                            "allowed: one sweep name per arm", pf.path)
        spec_names[spec.name] = a.name
        cfg = spec.train_config(spec.points[0], 0)
        arms.append(Arm(a.name, a.spec, a.existing, group_id(cfg), spec.name,
                        hashlib.sha256(Path(a.spec).read_bytes()).hexdigest(), group_ids(cfg)))
    return Plan(**{f.name: getattr(pf, f.name) for f in fields(pf)} | {"arms": tuple(arms)})


def distinct_arms(plan: Plan) -> None:
    """Refuse two arms of one configuration: one configuration is one set of runs, so a second arm of it
    would train every seed again and compare the configuration with itself. Checked after the pins of a
    recorded plan, whose own message says when an arm was edited into another's configuration."""
    for j, a in enumerate(plan.arms):
        if same := next((b for b in plan.arms[:j] if set(b.ids) & set(a.ids)), None):
            raise PlanError(f"arms.{a.name}.spec", a.spec, f"resolves to arm {same.name}'s configuration (group_id "
                            f"{a.group_id[:12]}…); allowed: one arm per configuration, named in every check that "
                            "compares it", plan.path)


def decidable(plan: PlanFile) -> None:
    """Refuse a paired plan with a claim that no look can decide, whatever its data
    (``paired_design.deciding_looks``): its exact tests' smallest p at its most pairs is above what its last
    boundary asks, so every seed it trains would end "cannot tell"."""
    if not plan.paired:
        return
    for f, (claim, first) in enumerate(zip(plan.the_claims(), deciding_looks(plan))):
        if first is None:
            n, p, bound = last_look_gap(plan, f)
            m = plan.families().count(f)
            raise PlanError(f"claims.{claim.figure}", f"{len(family_checks(plan, f)[0])} check(s), at most {n} pairs",
                            f"no look can decide it, whatever the data: {n} pairs give p ≥ {p:.2g}, and its last "
                            f"boundary asks for p ≤ {bound:.2g} (alpha {plan.alpha:g} over {m} hypotheses); allowed: "
                            "a check of it with more pairs (pairs_per_look × max_looks)", plan.path)


def _own_runs(pf: PlanFile) -> None:
    """Refuse runs a plan may not count: an ``existing`` source inside another plan's data (a folder holding
    a looks.json, or below one: that plan's looks, whose seeds it tested), and seeds of its list that a
    plan beside it (the other ``*.yaml`` of its folder) also lists: each plan's fresh seeds are its own,
    so no plan re-tests another's runs, whole or hand-picked."""
    for a in pf.arms:
        for j, src in enumerate(a.existing):
            folder = Path(src.data).resolve()
            if owner := next((p for p in (folder, *folder.parents) if (p / LOOKS_FILE).is_file()), None):
                raise PlanError(f"arms.{a.name}.existing[{j}].data", src.data, f"allowed: a sweep's export, not a "
                                f"plan's runs ({owner / LOOKS_FILE} records them): a plan counts its own looks "
                                "and sweeps' runs only", pf.path)
    here = Path(pf.path).resolve()
    mine = set(pf.seeds)
    for other in sorted(here.parent.glob("*.yaml")):
        if other.resolve() == here:
            continue
        try:
            theirs = read_plan(other)
        except PlanError:
            continue  # not a plan, or a broken one: its own run says so
        if theirs.name != pf.name and (shared := sorted(mine & set(theirs.seeds))):
            raise PlanError("seeds", seed_ranges(shared), f"allowed: seeds no other plan lists (plan {theirs.name}, "
                            f"{other}, lists these too): a plan's seeds are fresh", pf.path)


# --------------------------------------------------------------------------------------
# the runs: which are finished, and their measures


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


def _seeds_arg(seeds: Sequence[int]) -> str:
    """--seeds for cher_sweep.run: a comma list; one seed gets a trailing comma (a bare "7" is a count)."""
    return ",".join(map(str, seeds)) + ("," if len(seeds) == 1 else "")


def _cost(plan: Plan, arm: Arm, seeds: list[int], runs: dict[int, RunValue], data: Path) -> str:
    """Core-hours of ``seeds`` at the mean time of this configuration's finished runs (the plan's, else
    any committed sweep's under ``data`` with the same group_id: the estimate only, never counted), or
    the sweep runner's own estimate when none has finished anywhere. Runs that measured their CPU time
    are averaged alone when there are any: a wall time taken beside other trials overstates the cost."""
    where = "in the plan's sources"
    if not runs:
        where = "in committed sweeps, not counted"
        for d in sorted(data.iterdir()) if data.is_dir() else []:
            if (d / SWEEP_FILE).exists():
                runs = {**runs, **{f"{d.name}/{k}": v for k, v in finished_runs(d, arm.ids, tolerant=True).items()}}
    if (mean := mean_trial_s(runs)) is not None:
        cpu = sum(r.cpu_measured for r in runs.values())
        what, used = ("CPU time", cpu) if cpu else ("wall time", len(runs))
        left = f"; {len(runs) - cpu} with wall time only left out" if cpu and cpu < len(runs) else ""
        per = core_hours(mean)
        return (f"≈ {per * len(seeds):.2f} core-hours ({per * 60:.1f} core-min a trial: the mean {what} of "
                f"{used} finished run(s) of this configuration, {where}{left})")
    cmd = [sys.executable, "-m", "cher_sweep.run", arm.spec, "--seeds", _seeds_arg(seeds),
           "--dry-run"] + (["--scale", plan.scale] if plan.scale else [])
    r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    total = [line for line in r.stdout.splitlines() if line.startswith("total:")]
    return (f"{total[0].split(', ≈ ', 1)[-1].strip()}: cher_sweep.run --dry-run's estimate from rates measured now "
            "(no finished run of this configuration yet)") if total else "no estimate (cher_sweep.run --dry-run failed)"


def _command(plan: Plan, arm: Arm, seeds: list[int], k: int, a: argparse.Namespace,
             cpus: int | None, limit: int | None) -> list[str]:
    storage = Path(a.storage) / plan.name / f"look{k}"
    cmd = [sys.executable, "-m", "cher_sweep.run", arm.spec, "--storage", str(storage)]
    if (storage / arm.spec_name / TUNER_FILE).exists():
        cmd.append("--resume")  # the look began in an earlier session: Tune keeps its finished trials
    else:
        cmd += ["--seeds", _seeds_arg(seeds)] + (["--scale", plan.scale] if plan.scale else [])
        cmd += [f"--max-concurrent={limit}"] if limit else []
        exp = storage / arm.spec_name
        if exp.is_dir() and _never_trained(exp) and (exp / SWEEP_FILE).exists():
            # a start stopped before Tune began (a Ctrl-C while Ray started): --resume cannot continue it
            # ("nothing to resume"), and its sweep.json makes it a sweep a new run refuses; nothing trained
            # there (only the lock and sweep.json), so it is started anew
            cmd.append("--overwrite")
    cmd += [f"--num-cpus={cpus}"] if cpus else []
    print(f"look {k}: {arm.name}: seeds {','.join(map(str, seeds))}: {' '.join(cmd[1:])}", file=sys.stderr, flush=True)
    return cmd


def _never_trained(exp: Path) -> bool:
    """Whether a sweep folder holds nothing but what cher_sweep.run writes before Tune starts: its lock and
    sweep.json (no Tune state, no trial folder)."""
    return all(p.name in (LOCK_FILE, SWEEP_FILE) and p.is_file() and not p.is_symlink() for p in exp.iterdir())


def cpu_shares(n: int, cpus: int) -> list[list[int]]:
    """``n`` arms side by side on ``cpus`` CPUs: groups of at most ``cpus`` arms, one after another, and
    each arm's CPUs within its group (the remainder to the first arms)."""
    out = []
    for g in range(0, n, cpus):
        w = min(cpus, n - g)
        out.append([cpus // w + (i < cpus % w) for i in range(w)])
    return out


def _interrupted(plan: Plan, k: int) -> int:
    print(f"\ninterrupted in look {k}; continue with: python -m analysis.decide {plan.path}", file=sys.stderr)
    return INTERRUPTED


def _wait(procs: Sequence[subprocess.Popen], every: float, tick) -> list[int]:
    """Each process's exit status, calling ``tick()`` every ``every`` seconds while any still runs (0: never)."""
    due = time.monotonic() + every
    while every > 0 and (running := [p for p in procs if p.poll() is None]):
        try:
            running[0].wait(timeout=max(0.0, due - time.monotonic()))
        except subprocess.TimeoutExpired:
            tick()
            due = time.monotonic() + every
    return [p.wait() for p in procs]


def _export_finished(plan: Plan, arms: Sequence[Arm], k: int, a: argparse.Namespace) -> None:
    """Export the finished trials of the arms training now, so that a session that ends mid-look leaves
    them in --data (the look's end exports every trial again). A failed export waits for the next tick:
    the trials stay in their Tune folder."""
    for arm in arms:
        before = _exported(plan, arm, Path(a.data), k)
        try:
            export_look(plan, arm, Path(a.storage), Path(a.data), k, finished_only=True, quiet=True)
        except (OSError, ConfigError, AnalysisError) as e:
            print(f"warning: look {k}, {arm.name}: exporting its finished trials failed this time ({e}); "
                  "they stay in their Tune folder", file=sys.stderr)
            continue
        if (after := _exported(plan, arm, Path(a.data), k)) > before:
            print(f"look {k}, {arm.name}: {after} finished trial(s) exported to {look_dir(Path(a.data), plan, k)}",
                  file=sys.stderr)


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
    taking = look_claims(plan, per_check)
    done = set(state.get("early", {}).get("families", ()))
    if not ready or set(ready) == set(taking) or {figures[f] for f in ready} <= done:
        return  # nothing new; or every claim is ready, and the whole look is recorded instead
    used = {a for f in ready for i in taking[f] for a in plan.checks[i].uses()}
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
    arms = {f: {a for i in cs for a in plan.checks[i].uses()} for f, cs in look_claims(plan, per_check).items()}
    if len(arms) < 2:
        return ""
    total = sum(map(len, missing.values()))
    order = [a.name for a in plan.arms]
    return "each claim is tested once its arms finish the look: " + "; ".join(
        f"{claims[f].figure} after {', '.join(sorted(u, key=order.index))} "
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


def _exported(plan: Plan, arm: Arm, data: Path, k: int) -> int:
    dest = look_dir(data, plan, k) / arm.spec_name
    return sum(1 for p in dest.iterdir() if p.is_dir() and not p.name.startswith(".")) if dest.is_dir() else 0


def _train(plan: Plan, to_train: list[tuple[Arm, list[int]]], k: int, a: argparse.Namespace,
           exported=None) -> int:
    """Train the arms' seeds of look ``k``; 2 as soon as a ``cher_sweep.run`` refuses its input, 130 on
    Ctrl-C, else the last exit status. With ``--arms-at-once`` up to ``--num-cpus`` arms train side by side, one
    ``cher_sweep.run`` (and one local Ray) each, the CPUs split between them: one after another, each arm's
    last seeds would leave cores idle while the next arm waits. ``exported(arms)``, called every
    ``--export-every`` seconds and once each group of arms ends, exports their finished trials (default
    ``_export_finished``) and may test what they complete (``_test_early``)."""
    if exported is None:
        exported = lambda arms: _export_finished(plan, arms, k, a)  # noqa: E731
    shares = cpu_shares(len(to_train), a.num_cpus) if a.arms_at_once else [[a.num_cpus]] * len(to_train)
    rc, g = 0, 0
    for cpus in shares:
        group, g = to_train[g:g + len(cpus)], g + len(cpus)
        # side by side, each arm's trial limit is its share of the CPUs (or less, with --max-concurrent)
        limits = [min(c, a.max_concurrent or c) for c in cpus] if a.arms_at_once else [a.max_concurrent] * len(group)
        procs = [subprocess.Popen(_command(plan, arm, seeds, k, a, c, lim))
                 for (arm, seeds), c, lim in zip(group, cpus, limits)]
        try:
            rcs = _wait(procs, a.export_every, lambda: exported([arm for arm, _ in group]))
        except KeyboardInterrupt:
            for p in procs:  # the same Ctrl-C reached each run, which stops its trials where they resume
                p.wait()
            return _interrupted(plan, k)
        if 2 in rcs:
            return 2
        if INTERRUPTED in rcs:
            # An arm stopped by a SIGINT that decide itself did not see (a job started in the background with
            # `&` ignores SIGINT, the runs catch it anyway): the later groups must not start on its CPUs.
            return _interrupted(plan, k)
        exported([arm for arm, _ in group])
        rc = rcs[-1]
    return rc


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
        plan = load_plan(a.plan)
        state = read_state(plan, data) or {"plan": plan.path, "plan_sha256": plan.sha256,
                                           "arms": {a.name: a.pin() for a in plan.arms}, "looks": []}
        distinct_arms(plan)
        decidable(plan)
        if not a.report_only and not a.dry_run:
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
                          f"{_cost(plan, arm, seeds, runs[arm_name], data)}")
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
            _export_finished(plan, arms, k, a)
            try:
                _test_early(plan, state, data, reports, k, per_check)
            except ConfigError as e:  # the look's end tests it again, and says so
                print(f"warning: look {k}: {e}", file=sys.stderr)

        to_train = [(plan.arm(n), s) for n, s in missing.items() if s]
        if (rc := _train(plan, to_train, k, a, exported)) in (2, INTERRUPTED):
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
