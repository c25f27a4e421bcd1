"""python -m analysis.export SWEEP_DIR [...] --to DIR — the small data of a sweep, for committing.

Copies what the tables and figures are computed from, and nothing that only resumes a run:
``sweep.json``, and per trial ``curves.csv``, ``provenance.json`` and ``error.txt`` (so a failed
trial stays visible), plus CHER's selection snapshots (``--snapshots``, for Fig. 2b/c). Tune's
own state, checkpoints and replay chunks stay behind. ``python -m analysis DIR/<sweep>`` reads the
copy exactly as it reads the original folder.
"""

from __future__ import annotations

import argparse
import shutil
import sys
from pathlib import Path

from .load import AnalysisError, resolve_sweep_dirs

TRIAL_FILES = ("curves.csv", "provenance.json", "error.txt")


def export_sweep(src: Path, dest_root: Path, snapshots: bool = False) -> tuple[Path, int]:
    """Copy ``src``'s small data to ``dest_root/<src.name>``, replacing an earlier copy.
    Returns the copy's folder and its number of trials."""
    dest = dest_root / src.name
    if dest.exists():
        # A stale trial folder (one a later --overwrite removed) must not survive into the copy.
        shutil.rmtree(dest)
    dest.mkdir(parents=True)
    if (src / "sweep.json").exists():
        shutil.copy2(src / "sweep.json", dest / "sweep.json")
    n = 0
    for trial in sorted(p for p in src.iterdir() if p.is_dir() and (p / "curves.csv").exists()):
        n += 1
        out = dest / trial.name
        out.mkdir()
        for f in TRIAL_FILES:
            if (trial / f).exists():
                shutil.copy2(trial / f, out / f)
        if snapshots:
            for snap in sorted(trial.glob("seed_*/selection_snapshots/*.npz")):
                target = out / snap.relative_to(trial)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(snap, target)
    return dest, n


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m analysis.export", description=__doc__.splitlines()[0])
    p.add_argument("sweeps", nargs="+", help="Tune experiment folders (results/<sweep>), or a storage folder of them")
    p.add_argument("--to", required=True, help="folder to copy into (each sweep lands in <to>/<sweep>)")
    p.add_argument("--snapshots", action="store_true", help="also copy CHER's selection snapshots (.npz)")
    a = p.parse_args(argv)
    try:
        dirs = resolve_sweep_dirs(a.sweeps)
    except AnalysisError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for d in dirs:
        dest, n = export_sweep(d, Path(a.to), a.snapshots)
        size = sum(f.stat().st_size for f in dest.rglob("*") if f.is_file())
        print(f"exported: {d} → {dest} ({n} trials, {size / 1e6:.2f} MB)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
