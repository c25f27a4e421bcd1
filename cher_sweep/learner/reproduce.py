"""Train a committed run again and compare it with its record: does this code give the same curve?

A trial folder holds ``provenance.json`` (each seed's whole TrainConfig) and ``curves.csv`` (its epochs).
Every random draw comes from the run's seed, so the same code on the same kind of CPU gives the same curve
bit for bit. A run that does not reproduce was trained by code that draws or computes differently (its
folder's ``../sweep.json`` names that code's git commit), or on a CPU whose float kernels round differently
(``provenance.json``'s ``machine``, recorded since 2026-12-24). ``--epochs N`` retrains and compares only
the first N epochs (a HandReach run costs about 3.5 core-min an epoch): nothing in an epoch depends on how
many follow.

    python -m cher_sweep.reproduce reports/data/tuned_fetchreach/look1/fetchreach_cher/cher_FetchReach_s7000_21d94_00000

Exit 0: every run the same; 1: a run differs; 2: a folder that holds no run.
"""

from __future__ import annotations

import csv
import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from .. import metrics as M
from ..cli import ArgumentParser
from ..config import TrainConfig
from ..schema import ConfigError
from .train import TrainingError, machine, run_training


class NoRun(ValueError):
    """A folder that holds no run to retrain; one line."""


def trial_dirs(paths: list[str]) -> list[Path]:
    """Each path a trial folder (its provenance.json), or a folder of them (one level down)."""
    out = []
    for p in map(Path, paths):
        if not p.is_dir():
            raise NoRun(f"{p}: no such folder")
        if (p / "provenance.json").is_file():
            out.append(p)
            continue
        found = sorted(d for d in p.iterdir() if (d / "provenance.json").is_file())
        if not found:
            raise NoRun(f"{p}: no provenance.json in it or in its subfolders; allowed: a trial folder of a "
                        "sweep or of reports/data")
        out += found
    return out


@dataclass(frozen=True)
class Record:
    """A trial folder as read: per seed its TrainConfig and its curves.csv rows (as written), the seeds
    recorded as diverged, and the machine provenance.json records (None: a run from before it did)."""

    trial: Path
    configs: dict[int, TrainConfig]
    rows: dict[int, list[dict[str, str]]]
    diverged: list[int]
    machine: Any


def recorded(trial: Path) -> Record:
    """``trial``'s Record; NoRun (one line) for a folder whose files do not hold one."""
    try:
        prov = json.loads((trial / "provenance.json").read_text())
        configs = {}
        for s, c in prov["train_configs"].items():
            try:
                configs[int(s)] = TrainConfig.from_dict(c)
            except ConfigError as e:
                raise NoRun(str(ConfigError(f"train_configs.{s}.{e.key}", e.value, e.allowed,
                                            f"{trial}/provenance.json"))) from None
        with open(trial / "curves.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        by_seed: dict[int, list[dict[str, str]]] = {s: [] for s in configs}
        for r in rows:
            by_seed.setdefault(int(r[M.SEED]), []).append(r)
        diverged = [int(s) for s in prov.get("diverged", [])]
    except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
        if isinstance(e, NoRun):
            raise
        raise NoRun(f"{trial}: cannot read its run ({e.__class__.__name__}: {e})") from None
    return Record(trial, configs, by_seed, diverged, prov.get("machine"))


def first_difference(history: list[dict[str, Any]], rows: list[dict[str, str]]) -> str | None:
    """Where a retrained history first departs from the recorded rows, epoch by epoch and metric by metric
    (clocks left out: they differ between any two runs), compared as curves.csv writes them; None: nowhere."""
    if len(history) != len(rows):
        return f"{len(history)} epochs retrained, {len(rows)} recorded"
    for h, r in zip(history, rows):
        for k, v in h.items():
            if k in M.CLOCKS or k not in r:
                continue
            if str(M.csv_cell(v)) != r[k]:
                return f"epoch {h[M.EPOCH]}: {k} is {M.csv_cell(v)}, recorded {r[k]}"
    return None


def reproduce(rec: Record, epochs: int | None = None) -> Iterator[tuple[int, str | None, int | None]]:
    """Per recorded seed of ``rec``: (seed, where it first differs or None for the same curve, the epochs
    compared where fewer than asked, else None). A run still training (fewer epochs recorded than configured,
    not diverged: a Tune trial folder mid-sweep) is compared on the epochs it has."""
    for seed, cfg in rec.configs.items():
        want = rec.rows.get(seed, [])
        asked = min(epochs or cfg.epochs, cfg.epochs)
        n = min(asked, len(want)) if seed not in rec.diverged and want else asked
        if n != cfg.epochs:
            cfg = TrainConfig.from_dict({**cfg.to_dict(), "epochs": n})
        want, short = want[:n], (n if n < asked else None)
        try:
            got = run_training(cfg)
        except TrainingError as e:
            yield seed, None if seed in rec.diverged else f"diverged ({e}), recorded as trained", short
            continue
        yield seed, "trained, recorded as diverged" if seed in rec.diverged else first_difference(got, want), short


def _commit(trial: Path) -> str:
    try:
        return json.loads((trial.parent / "sweep.json").read_text()).get("git_commit") or "unknown"
    except (OSError, ValueError, AttributeError):
        return "unknown"


def machine_words(recorded_on: Any, here: dict[str, str]) -> str:
    """Whether a differing run may owe it to its CPU: the machine its provenance.json records (``machine``)
    against this one."""
    if not isinstance(recorded_on, dict):
        return "its machine is not recorded (a run from before provenance.json recorded it)"
    if recorded_on == here:
        return f"on a machine of this kind ({here['cpu']}, torch kernels {here['torch_kernels']}): the code differs"
    was = f"{recorded_on.get('cpu', '?')}, torch kernels {recorded_on.get('torch_kernels', '?')}"
    return (f"trained on {was}; this is {here['cpu']}, torch kernels {here['torch_kernels']}: their floats may "
            "round differently")


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m cher_sweep.reproduce", description=__doc__.splitlines()[0])
    p.add_argument("trials", nargs="+", help="trial folders (provenance.json + curves.csv), or folders of them")
    p.add_argument("--epochs", type=int, help="retrain and compare only the first N epochs of each run")
    a = p.parse_args(argv)
    if a.epochs is not None and a.epochs < 1:
        print(f"error: command line: --epochs: got {a.epochs}; allowed: an integer ≥ 1", file=sys.stderr)
        return 2
    try:
        records = [recorded(t) for t in trial_dirs(a.trials)]  # every folder read before the first (long) training
    except NoRun as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    here, differ = machine(), 0
    for rec in records:
        t = rec.trial
        for seed, diff, short in reproduce(rec, a.epochs):
            if diff is None:
                part = f" (epochs 1–{short} of {rec.configs[seed].epochs}: all it has so far)" if short else ""
                print(f"{t} seed {seed}: the same curve{part}", flush=True)
            else:
                differ += 1
                print(f"{t} seed {seed}: differs: {diff} (trained at git commit {_commit(t)[:12]}; "
                      f"{machine_words(rec.machine, here)})", flush=True)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
