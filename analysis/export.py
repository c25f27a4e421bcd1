"""python -m analysis.export SWEEP_DIR [...] --to DIR — the small data of a sweep, for committing.

Copies what the tables and figures are computed from, and nothing that only resumes a run:
``sweep.json``, and per trial ``curves.csv``, ``provenance.json`` and ``error.txt`` (so a failed
trial stays visible), plus CHER's selection snapshots (``--snapshots``, for Fig. 2b/c). With
``--finished-only`` it copies only the trials whose every seed has reached its planned epochs, so a sweep
still running can be exported and committed a finished trial at a time; with ``--merge`` the earlier
copy's trials that the sweep lacks stay (a sweep run in parts, each in a fresh storage folder), and its
``sweep.json`` lists every part under ``parts`` (commit, creation time, versions, seeds). Tune's
own state, checkpoints and replay chunks stay behind. ``python -m analysis DIR/<sweep>`` reads the
copy exactly as it reads the original folder.

It never deletes or writes into what it exports: a destination that is a source, holds one or lies
inside one is refused (exit 2), and each copy is written beside the destination and renamed into
place, so a failure midway leaves the earlier copy as it was (exit 1). It replaces only what it can
prove is an earlier export: a folder ``<to>/<sweep>`` holding anything an export does not write (a note,
a source tree, a link) is refused (exit 2) and left as it is. It never follows a symbolic link out of
the source: a link among a sweep's files is left out, with a warning naming it.

``--finished-only`` counts a trial as done when every seed has reached its planned epochs, diverged
(provenance.json lists it; the trial stopped and is never retried) or errored (Tune's error.txt): the
committed data keeps the runs that went wrong, with their error, so a method that diverges is not
compared on its good runs alone.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
from pathlib import Path

from cher_sweep.cli import ArgumentParser, folder_refusal
from cher_sweep.layout import CURVES_FILE, ERROR_FILE, PROVENANCE_FILE, SWEEP_FILE, TRIAL_FILES

from .load import AnalysisError, read_curve_files, resolve_sweep_dirs, run_progress


class ExportError(ValueError):
    """A destination the export refuses (it would delete or write into a source)."""


def _within(a: Path, b: Path) -> bool:
    """Whether a is b or inside it (resolved paths)."""
    return a == b or b in a.parents


def check_destinations(sources: list[Path], dest_root: Path) -> None:
    """Refuse an export that would delete or write into what it reads: each copy ``dest_root/<name>``
    is replaced whole, so it must not be a source, contain one (the source is deleted with it) or
    lie inside one (the copy lands in, and a later export reads, the sweep itself); and two sources
    of one name would land in one copy. Compared after resolving symbolic links."""
    root = dest_root.resolve()
    resolved = [s.resolve() for s in sources]
    for src in resolved:
        if _within(root, src):
            raise ExportError(f"--to {dest_root}: is or lies inside the sweep {src} being exported; "
                              "allowed: a folder outside it")
    seen: dict[str, Path] = {}
    for src in resolved:
        dest = root / src.name
        for other in resolved:
            if _within(other, dest):
                raise ExportError(f"--to {dest_root}: the copy of {src} would replace {dest}, which "
                                  f"{'is' if other == dest else 'holds'} the sweep {other}; allowed: a folder "
                                  "that holds no sweep being exported")
        if src.name in seen:
            raise ExportError(f"--to {dest_root}: {seen[src.name]} and {src} would both be copied to {dest}")
        seen[src.name] = src


def _trials(src: Path) -> list[Path]:
    """The trial folders of ``src`` (those with a curves.csv), links left out."""
    return sorted(p for p in src.iterdir() if not p.is_symlink() and p.is_dir()
                  and (p / CURVES_FILE).is_file() and not (p / CURVES_FILE).is_symlink())


def finished_trials(src: Path) -> set[str]:
    """The trial folders of ``src`` that are done: every seed (those its provenance.json lists, else those in
    its curves.csv) has finished, as ``load.run_progress`` reads them (a half-written last line is no
    epoch), or diverged (provenance.json's "diverged"); or the trial errored (its error.txt)."""
    trials = _trials(src)
    prog = run_progress(read_curve_files([(str(t), str(t / CURVES_FILE)) for t in trials]))
    out = set()
    for t in trials:
        if (t / ERROR_FILE).is_file():
            out.add(t.name)
            continue
        try:
            prov = json.loads((t / PROVENANCE_FILE).read_text())
            listed = {int(x) for x in prov.get("seeds") or []}
            diverged = {int(d["seed"]) for d in prov.get("diverged") or []}
        except (OSError, ValueError, TypeError, AttributeError, KeyError):
            continue  # no readable provenance: its seeds are unknown, so it is not known to be finished
        runs = prog[prog["trial_dir"] == str(t)]
        finished = {int(x) for x in runs.loc[runs["finished"], "seed"]} | diverged
        wanted = listed or {int(x) for x in runs["seed"]}
        if wanted and wanted <= finished:
            out.add(t.name)
    return out


def _export_files(trial: Path) -> bool:
    """Whether a trial folder holds only what an export writes: TRIAL_FILES and selection snapshots."""
    for f in trial.rglob("*"):
        rel = f.relative_to(trial).parts
        if f.is_symlink():
            return False
        if len(rel) == 1 and (f.name in TRIAL_FILES and f.is_file() or f.is_dir() and f.name.startswith("seed_")):
            continue
        if len(rel) == 2 and rel[0].startswith("seed_") and rel[1] == "selection_snapshots" and f.is_dir():
            continue
        if len(rel) == 3 and rel[1] == "selection_snapshots" and f.suffix == ".npz" and f.is_file():
            continue
        return False
    return True


def check_replaceable(dest: Path, src: Path) -> None:
    """Refuse (ExportError) to replace ``dest`` unless it is provably an earlier export of ``src``'s
    sweep: a real folder holding only a sweep.json (of the same sweep name, where both have one) and
    trial folders of export files. An absent folder is fine."""
    if not dest.exists() and not dest.is_symlink():
        return
    why = ""
    if dest.is_symlink() or not dest.is_dir():
        why = "is a symbolic link" if dest.is_symlink() else "is not a folder"
    else:
        for e in sorted(dest.iterdir()):
            if e.name == SWEEP_FILE and e.is_file() and not e.is_symlink():
                if _sweep_name(e) not in (None, _sweep_name(src / SWEEP_FILE)) and (src / SWEEP_FILE).is_file():
                    why = f"its sweep.json is sweep {_sweep_name(e)!r}'s, not {_sweep_name(src / SWEEP_FILE)!r}'s"
                    break
                continue
            if e.is_dir() and not e.is_symlink() and _export_files(e):
                continue
            why = f"holds {e.name!r}, which an export does not write"
            break
    if why:
        raise ExportError(f"--to {dest.parent}: {dest} {why}, so it is not an earlier export of {src} and is not "
                          "replaced; move it away or export to another folder")


def _sweep_name(path: Path) -> str | None:
    try:
        name = json.loads(path.read_text()).get("name")
    except (OSError, ValueError, AttributeError):
        return None
    return name if isinstance(name, str) else None


def export_sweep(src: Path, dest_root: Path, snapshots: bool = False,
                 finished_only: bool = False, merge: bool = False) -> tuple[Path, int]:
    """Copy ``src``'s small data to ``dest_root/<src.name>``, replacing an earlier copy.
    Returns the copy's folder and its number of trials; with no trial to copy, nothing is written (0).

    ``merge``: the earlier copy's trial folders that ``src`` does not have stay in the new copy (a sweep run
    in parts on several machines, each part a fresh storage folder: a plan's look); a trial folder in both is
    the source's.

    The copy is written to a temporary folder beside the destination and renamed into place, so
    a failure midway leaves an earlier copy as it was; the earlier copy is replaced whole, since
    a stale trial folder (one a later --overwrite removed) must not survive into it."""
    check_destinations([src], dest_root)
    dest = dest_root / src.name
    check_replaceable(dest, src)
    dest_root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{src.name}.export-", dir=dest_root))
    try:
        n = _copy(src, tmp, snapshots, finished_only)
        if merge and dest.is_dir():
            _merge_records(dest / SWEEP_FILE, tmp / SWEEP_FILE)
            for trial in sorted(p for p in dest.iterdir() if p.is_dir() and not p.name.startswith(".")):
                if not (tmp / trial.name).exists():
                    shutil.copytree(trial, tmp / trial.name)
                    n += 1
        if n == 0:
            # nothing finished yet: a folder of a sweep.json alone is no sweep a reader (or decide) accepts,
            # so none is written, and an earlier copy stays as it is
            shutil.rmtree(tmp)
            return dest, 0
        if dest.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{src.name}.old-", dir=dest_root))
            dest.rename(old / src.name)
            tmp.rename(dest)
            shutil.rmtree(old)
        else:
            tmp.rename(dest)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return dest, n


PART_KEYS = ("git_commit", "created", "versions")


def _part(record: dict) -> dict:
    spec = record.get("spec")
    seeds = spec.get("seeds") if isinstance(spec, dict) else None
    return {k: record[k] for k in PART_KEYS if k in record} | ({"seeds": seeds} if seeds is not None else {})


def merged_record(old: dict, new: dict) -> dict:
    """The sweep.json of a merged copy: ``new`` (the part just exported), with ``parts`` listing every part
    so far, oldest first, and ``spec.seeds`` their union where every part lists its seeds (``new`` alone while
    every part is the same one).

    Without it a merge would keep the earlier parts' trials under the newest part's record alone: its commit,
    its versions and its seeds, which are not theirs. Re-exporting the same part adds no part."""
    earlier = old.get("parts") if isinstance(old.get("parts"), list) else [_part(old)]
    parts = [p for p in earlier if isinstance(p, dict)]
    if _part(new) not in parts:
        parts.append(_part(new))
    if len(parts) == 1:  # one part, exported again: its own record, as a plain export writes it
        return {k: v for k, v in new.items() if k != "parts"}
    out = dict(new, parts=parts)
    seeds = [p.get("seeds") for p in parts]
    if isinstance(new.get("spec"), dict) and all(isinstance(s, list) and all(type(x) is int for x in s) for s in seeds):
        out["spec"] = dict(new["spec"], seeds=sorted({x for s in seeds for x in s}))
    return out


def _merge_records(old_path: Path, new_path: Path) -> None:
    """Write ``merged_record`` of the earlier copy's sweep.json and the new one over the new one; where either
    is missing or unreadable (not a JSON object) the new one stays as it is."""
    try:
        old, new = json.loads(old_path.read_text()), json.loads(new_path.read_text())
    except (OSError, ValueError):
        return
    if isinstance(old, dict) and isinstance(new, dict):
        new_path.write_text(json.dumps(merged_record(old, new), indent=2) + "\n")


def _left_out(path: Path) -> None:
    print(f"warning: not exported: {path} is a symbolic link (an export copies only the sweep's own files)",
          file=sys.stderr)


def _copy_file(path: Path, target: Path) -> None:
    if path.is_symlink():
        _left_out(path)
    elif path.exists():
        shutil.copy2(path, target, follow_symlinks=False)


def _copy(src: Path, out_root: Path, snapshots: bool, finished_only: bool = False) -> int:
    _copy_file(src / SWEEP_FILE, out_root / SWEEP_FILE)
    n = 0
    done = finished_trials(src) if finished_only else None
    for link in sorted(p for p in src.iterdir() if p.is_symlink()):
        _left_out(link)
    for trial in _trials(src):
        if done is not None and trial.name not in done:
            continue
        n += 1
        out = out_root / trial.name
        out.mkdir()
        for f in TRIAL_FILES:
            _copy_file(trial / f, out / f)
        if snapshots:
            for snap in sorted(trial.glob("seed_*/selection_snapshots/*.npz")):
                if any(p.is_symlink() for p in (snap, snap.parent, snap.parent.parent)):
                    _left_out(snap)
                    continue
                target = out / snap.relative_to(trial)
                target.parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(snap, target, follow_symlinks=False)
    return n


def main(argv: list[str] | None = None) -> int:
    p = ArgumentParser(prog="python -m analysis.export", description=__doc__.splitlines()[0])
    p.add_argument("sweeps", nargs="+", help="Tune experiment folders (results/<sweep>), or a storage folder of them")
    p.add_argument("--to", required=True, help="folder to copy into (each sweep lands in <to>/<sweep>)")
    p.add_argument("--snapshots", action="store_true", help="also copy CHER's selection snapshots (.npz)")
    p.add_argument("--finished-only", action="store_true",
                   help="copy only the trials whose every seed has reached its planned epochs (a running sweep's "
                        "finished trials, for committing as they finish)")
    p.add_argument("--merge", action="store_true",
                   help="keep the earlier copy's trial folders that the sweep does not have (a sweep run in parts, "
                        "each in a fresh storage folder); without it the earlier copy is replaced whole")
    a = p.parse_args(argv)
    if refusal := folder_refusal("--to", a.to):
        print(f"error: {refusal}", file=sys.stderr)
        return 2
    try:
        dirs = resolve_sweep_dirs(a.sweeps)
        check_destinations([Path(d) for d in dirs], Path(a.to))
        for d in dirs:  # every copy is checked before the first one replaces anything
            check_replaceable(Path(a.to) / Path(d).name, Path(d))
    except (AnalysisError, ExportError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for d in dirs:
        try:
            dest, n = export_sweep(d, Path(a.to), a.snapshots, a.finished_only, a.merge)
        except OSError as e:
            print(f"error: exporting {d}: {e} (an earlier copy in {a.to} is left as it was)", file=sys.stderr)
            return 1
        if n == 0:
            print(f"nothing to export: {d} has no {'finished ' if a.finished_only else ''}trial yet "
                  f"({a.to} is left as it was)", file=sys.stderr)
            continue
        size = sum(f.stat().st_size for f in dest.rglob("*") if f.is_file())
        print(f"exported: {d} → {dest} ({n} trials, {size / 1e6:.2f} MB)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
