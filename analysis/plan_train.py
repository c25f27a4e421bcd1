"""Training a look: per arm, ``python -m cher_sweep.run SPEC --seeds … --storage <storage>/<plan>/look<k>``
as a subprocess (``--resume`` where the look began in an earlier session; analysis never imports the sweep
layer beyond its spec reader), one arm after another or side by side (``cpu_shares``), exporting each
arm's finished trials to ``--data`` while it trains (``export_finished``), and what a look would cost
(``cost_words``, for ``--dry-run``). ``a`` is ``analysis.decide``'s parsed command line: its
``storage``, ``data``, ``num_cpus``, ``max_concurrent``, ``arms_at_once`` and ``export_every``."""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path
from typing import Sequence

from cher_sweep.layout import LOCK_FILE, SWEEP_FILE, TUNER_FILE
from cher_sweep.metrics import core_hours
from cher_sweep.schema import ConfigError

from .load import AnalysisError
from .plan_file import Arm, Plan
from .plan_runs import RunValue, export_look, finished_runs, look_dir, mean_trial_s

INTERRUPTED = 130  # cher_sweep.run's exit status when a SIGINT stopped its trials where they resume


def _seeds_arg(seeds: Sequence[int]) -> str:
    """--seeds for cher_sweep.run: a comma list; one seed gets a trailing comma (a bare "7" is a count)."""
    return ",".join(map(str, seeds)) + ("," if len(seeds) == 1 else "")


def cost_words(plan: Plan, arm: Arm, seeds: list[int], runs: dict[int, RunValue], data: Path) -> str:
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


def train_command(plan: Plan, arm: Arm, seeds: list[int], k: int, a: argparse.Namespace,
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


def wait_all(procs: Sequence[subprocess.Popen], every: float, tick) -> list[int]:
    """Each process's exit status, calling ``tick()`` every ``every`` seconds while any still runs (0: never)."""
    due = time.monotonic() + every
    while every > 0 and (running := [p for p in procs if p.poll() is None]):
        try:
            running[0].wait(timeout=max(0.0, due - time.monotonic()))
        except subprocess.TimeoutExpired:
            tick()
            due = time.monotonic() + every
    return [p.wait() for p in procs]


def _exported(plan: Plan, arm: Arm, data: Path, k: int) -> int:
    dest = look_dir(data, plan, k) / arm.spec_name
    return sum(1 for p in dest.iterdir() if p.is_dir() and not p.name.startswith(".")) if dest.is_dir() else 0


def export_finished(plan: Plan, arms: Sequence[Arm], k: int, a: argparse.Namespace) -> None:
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


def train_look(plan: Plan, to_train: list[tuple[Arm, list[int]]], k: int, a: argparse.Namespace,
               exported=None) -> int:
    """Train the arms' seeds of look ``k``; 2 as soon as a ``cher_sweep.run`` refuses its input, 130 on
    Ctrl-C, else the last exit status. With ``--arms-at-once`` up to ``--num-cpus`` arms train side by side, one
    ``cher_sweep.run`` (and one local Ray) each, the CPUs split between them: one after another, each arm's
    last seeds would leave cores idle while the next arm waits. ``exported(arms)``, called every
    ``--export-every`` seconds and once each group of arms ends, exports their finished trials (default
    ``export_finished``) and may test what they complete (``analysis.decide._test_early``)."""
    if exported is None:
        exported = lambda arms: export_finished(plan, arms, k, a)  # noqa: E731
    shares = cpu_shares(len(to_train), a.num_cpus) if a.arms_at_once else [[a.num_cpus]] * len(to_train)
    rc, g = 0, 0
    for cpus in shares:
        group, g = to_train[g:g + len(cpus)], g + len(cpus)
        # side by side, each arm's trial limit is its share of the CPUs (or less, with --max-concurrent)
        limits = [min(c, a.max_concurrent or c) for c in cpus] if a.arms_at_once else [a.max_concurrent] * len(group)
        procs = [subprocess.Popen(train_command(plan, arm, seeds, k, a, c, lim))
                 for (arm, seeds), c, lim in zip(group, cpus, limits)]
        try:
            rcs = wait_all(procs, a.export_every, lambda: exported([arm for arm, _ in group]))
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
