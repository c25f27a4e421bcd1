"""Read Ray Tune experiment folders written by ``cher_sweep.run`` into one tidy DataFrame.

A sweep folder ``<storage>/<name>/`` holds Tune's own files (``experiment_state-*.json``,
``tuner.pkl``, ...), our ``sweep.json``, and one folder per trial. Each trial folder holds
Tune's ``progress.csv``/``params.json``/``result.json`` and ours:

* ``curves.csv`` — one row per (seed, epoch), appended after every epoch: provenance
  columns (``PROVENANCE_COLUMNS``) then the metrics of ``cher_sweep.metrics``;
* ``provenance.json`` — seeds, the full train config per seed, package versions;
* ``seed_<seed>/selection_snapshots/epoch_XXX.npz`` — CHER's selection at some epochs.

``load_sweeps`` returns a ``Results``: the frame (one row per trial × seed × epoch, every
metric a column, plus ``trial_dir``), one ``Sweep`` per folder (sweep.json, versions, warnings)
and the configuration columns that identify "one configuration trained on several seeds".

Loading is meant to run while a sweep is still writing: a half-written last line of a
curves.csv is dropped, duplicated epochs (a trial restored from a checkpoint re-appending)
keep the last row, and unfinished runs are reported as warnings, not errors.
"""

from __future__ import annotations

import atexit
import io
import json
import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np
import pandas as pd

from cher_sweep import metrics as M
from cher_sweep.config import METHOD_SECTIONS
from cher_sweep.yamlutil import flatten
from cher_sweep.layout import (CURVES_FILE, ERROR_FILE, PROVENANCE_FILE, READ_FILES, SWEEP_FILE, is_sweep_folder,
                               is_trial_folder)
from cher_sweep.metrics import BOUNDS, Bound
from cher_sweep.uri import is_uri, redact

PROVENANCE_COLUMNS = M.PROVENANCE_COLUMNS
STRING_COLUMNS = ("sweep", "trial_id", "group_id", "env", "method", "cher_variant", "lambda_schedule", "scale")
FLOAT_COLUMNS = ("lambda0", "eta", "fixed_lambda")
INT_COLUMNS = ("seed", "workers", "epochs_planned", M.EPOCH)

# What makes one configuration: rows that agree on these (plus any extra config key found to vary,
# see ``Results.extra_columns``) are seeds of the same configuration.
CONFIG_COLUMNS = ("sweep", "env", "method", "cher_variant", "lambda_schedule", "lambda0", "eta",
                  "fixed_lambda", "scale", "workers")
RUN_COLUMNS = ("trial_dir", "seed")  # one learning run (a trial may train several seeds)

# Train-config keys already represented by a provenance column (or meaningless for grouping).
_CONFIG_KEYS_COVERED = {
    "env", "method", "seed", "scale", "workers", "epochs", "snapshot_epochs", "device",
    "cher.variant", "cher.lambda0", "cher.eta", "cher.fixed_lambda", "cher.lambda_schedule",
}




class AnalysisError(Exception):
    """A problem with the user's input folders; the CLI prints it as one line and exits 2."""


@dataclass
class Sweep:
    """One Tune experiment folder."""

    path: Path
    name: str
    meta: dict[str, Any]  # sweep.json ({} when missing)
    n_trial_dirs: int
    trials_without_curves: list[str] = field(default_factory=list)
    errored_trials: list[str] = field(default_factory=list)
    provenance: dict[str, dict[str, Any]] = field(default_factory=dict)  # trial dir path → provenance.json
    warnings: list[str] = field(default_factory=list)
    # Plans whose looks this (pooled) sweep holds: they decide its pairs, so it makes no decisions itself.
    decided_by: tuple[str, ...] = ()

    @property
    def versions(self) -> dict[str, Any]:
        if self.meta.get("versions"):
            return dict(self.meta["versions"])
        for p in self.provenance.values():
            if p.get("versions"):
                return dict(p["versions"])
        return {}


@dataclass
class Results:
    frame: pd.DataFrame  # one row per (trial, seed, epoch)
    sweeps: list[Sweep]
    extra_columns: list[str]  # config keys (dotted, e.g. "cher.proximity") that vary besides CONFIG_COLUMNS

    @property
    def config_columns(self) -> list[str]:
        return list(CONFIG_COLUMNS) + list(self.extra_columns)

    @property
    def warnings(self) -> list[str]:
        return [w for s in self.sweeps for w in s.warnings]

    def sweep(self, name: str) -> Sweep:
        for s in self.sweeps:
            if s.name == name:
                return s
        raise KeyError(name)


# --------------------------------------------------------------------------------------
# folder detection


def _is_trial_dir(d: os.DirEntry | Path) -> bool:
    return is_trial_folder(os.listdir(d))


def _is_tune_folder(path: Path) -> bool:
    # runs, not a record of a start: a folder with only sweep.json (a start stopped before Tune began) is not one
    return is_sweep_folder(os.listdir(path), lambda: any(e.is_dir() and _is_trial_dir(e) for e in os.scandir(path)),
                           record_counts=False)


def resolve_sweep_dirs(paths: Sequence[str | os.PathLike]) -> list[Path]:
    """Check each path is a Tune experiment folder; a storage folder holding sweeps expands to them.

    Raises AnalysisError("<path>: ...") for a missing, empty or non-Tune folder.
    """
    if not paths:
        raise AnalysisError("no sweep folders given (is results/ empty? run a sweep first)")
    out: list[Path] = []
    for raw in paths:
        p = Path(raw)
        if not p.exists():
            raise AnalysisError(f"{raw}: no such folder")
        if not p.is_dir():
            raise AnalysisError(f"{raw}: not a folder (expected a Tune experiment folder, results/<sweep>)")
        entries = [e for e in os.scandir(p) if not e.name.startswith(".")]
        if not entries:
            raise AnalysisError(f"{raw}: empty folder (no Tune experiment state, no trials)")
        if _is_tune_folder(p):
            out.append(p)
            continue
        inner = sorted(Path(e.path) for e in entries if e.is_dir() and _is_tune_folder(Path(e.path)))
        if inner:  # e.g. `python -m analysis results`: every sweep in the storage folder
            out.extend(inner)
            continue
        raise AnalysisError(f"{raw}: not a Tune experiment folder (no experiment_state-*.json and no "
                            f"trial folders with progress.csv or params.json)")
    seen, uniq = set(), []
    for p in out:
        r = p.resolve()
        if r not in seen:
            seen.add(r)
            uniq.append(p)
    return uniq


# --------------------------------------------------------------------------------------
# storage URIs



def _wanted(rel: str) -> bool:
    parts = rel.split("/")
    if any(p.startswith("checkpoint_") or p == "replay" for p in parts[:-1]):
        return False
    name = parts[-1]
    return (name in READ_FILES or name.startswith("experiment_state-")
            or (name.endswith(".npz") and len(parts) > 1 and parts[-2] == "selection_snapshots"))


def fetch_storage(uri: str, dest: str | os.PathLike) -> Path:
    """Copy what analysis reads of a sweep (or of a folder of sweeps) at a storage URI that
    pyarrow.fs opens (s3://bucket/prefix, gs://…; S3 endpoint and credentials from the usual AWS_*
    variables, e.g. AWS_ENDPOINT_URL, or ?endpoint_override=host:port&scheme=http) to
    ``dest/<last path component>``, keeping the layout. Returns that local folder."""
    import pyarrow.fs as pafs  # noqa: PLC0415  (pandas' and Ray's dependency; only needed here)
    try:
        fs, root = pafs.FileSystem.from_uri(uri)
        root = root.rstrip("/")
        if fs.get_file_info(root).type != pafs.FileType.Directory:
            raise AnalysisError(f"{redact(uri)}: no such folder")
        base = Path(dest) / (root.rsplit("/", 1)[-1] or "storage")
        base.mkdir(parents=True, exist_ok=True)
        for info in fs.get_file_info(pafs.FileSelector(root, recursive=True)):
            rel = info.path[len(root):].lstrip("/")
            if info.type != pafs.FileType.File or not _wanted(rel):
                continue
            target = base / rel
            target.parent.mkdir(parents=True, exist_ok=True)
            with fs.open_input_stream(info.path) as src:
                target.write_bytes(src.read())
    except (OSError, ValueError) as e:  # pyarrow's errors: unreachable endpoint, credentials, bad URI
        raise AnalysisError(redact(f"{uri}: {str(e).strip().splitlines()[0]}")) from None
    return base


# --------------------------------------------------------------------------------------
# reading


def read_curve_files(files: list[tuple[str, str]]) -> pd.DataFrame:
    """Parse many curves.csv at once: files with the same header are concatenated and parsed in one
    ``read_csv`` call (≈100× faster than one call per file). files: [(trial_dir, path)]."""
    groups: dict[bytes, tuple[list[bytes], list[str], list[int]]] = {}
    for trial_dir, path in files:
        with open(path, "rb") as f:
            data = f.read()
        if not data.endswith(b"\n"):
            # The writer may be mid-line: keep only complete lines.
            data = data[: data.rfind(b"\n") + 1]
        nl = data.find(b"\n")
        if nl < 0:
            continue
        header, body = data[:nl].rstrip(b"\r"), data[nl + 1:]
        if header in body:  # a header written again (e.g. after a restore): drop those lines
            body = b"".join(ln for ln in body.splitlines(keepends=True) if ln.rstrip(b"\r\n") != header)
        n = body.count(b"\n")
        if n == 0:
            continue
        bodies, dirs, counts = groups.setdefault(header, ([], [], []))
        bodies.append(body)
        dirs.append(trial_dir)
        counts.append(n)
    frames = []
    for header, (bodies, dirs, counts) in groups.items():
        cols = header.decode().split(",")
        dtype = {c: str for c in STRING_COLUMNS if c in cols}
        df = pd.read_csv(io.BytesIO(header + b"\n" + b"".join(bodies)), dtype=dtype, keep_default_na=True,
                         skip_blank_lines=False)
        if len(df) != sum(counts):  # blank lines etc.: fall back to exact per-file parsing
            parts = [pd.read_csv(io.BytesIO(header + b"\n" + b), dtype=dtype) for b in bodies]
            counts = [len(x) for x in parts]
            df = pd.concat(parts, ignore_index=True)
        df["trial_dir"] = np.repeat(np.array(dirs, dtype=object), counts)
        frames.append(df)
    if not frames:
        return pd.DataFrame(columns=list(PROVENANCE_COLUMNS) + [M.EPOCH, "trial_dir"])
    return pd.concat(frames, ignore_index=True, sort=False)


def _read_json(path: Path) -> dict[str, Any]:
    try:
        with open(path) as f:
            d = M.from_strict(json.load(f))
        return d if isinstance(d, dict) else {}
    except (OSError, ValueError):
        return {}


def _read_provenance(path: Path) -> dict[str, Any]:
    """provenance.json, which says what configuration a trial's runs are: unreadable is an error, not {}
    (an empty record would pool the trial with configurations it differs from). The trainable writes it
    whole (write, then rename), so a running sweep never shows a half-written one."""
    try:
        with open(path) as f:
            d = M.from_strict(json.load(f))
    except (OSError, UnicodeDecodeError) as e:
        raise AnalysisError(f"{path}: cannot read it ({e.__class__.__name__}: {e})") from None
    except ValueError as e:
        raise AnalysisError(f"{path}: not valid JSON ({e}); it records the trial's configuration, so its "
                            f"runs cannot be analysed without it (restore it from the sweep's storage)") from None
    if not isinstance(d, dict) or not isinstance(d.get("train_configs"), dict):
        keys = "" if not isinstance(d, dict) else " with keys " + ", ".join(sorted(d)[:6])
        raise AnalysisError(f"{path}: not a provenance record (expected a JSON object with a train_configs object, "
                            f"got {type(d).__name__}{keys})")
    return d


def _load_one(path: Path) -> tuple[Sweep, pd.DataFrame]:
    meta = _read_json(path / SWEEP_FILE)
    files, no_curves, errored, prov = [], [], [], {}
    n_trials = 0
    for e in os.scandir(path):
        if not e.is_dir() or e.name.startswith("."):
            continue
        curves = os.path.join(e.path, CURVES_FILE)
        has_curves = os.path.exists(curves)
        if not has_curves and not _is_trial_dir(Path(e.path)):
            continue
        n_trials += 1
        if has_curves:
            files.append((e.path, curves))
        else:
            no_curves.append(e.name)
        if os.path.exists(os.path.join(e.path, ERROR_FILE)):
            errored.append(e.name)
        pj = os.path.join(e.path, PROVENANCE_FILE)
        if os.path.exists(pj):
            prov[e.path] = _read_provenance(Path(pj))
    files.sort()
    df = read_curve_files(files)
    # A trial writes provenance.json before its first epoch, so rows without one are a damaged copy.
    for tdir in sorted(set(df["trial_dir"]) - set(prov)) if len(df) else ():
        seeds = ", ".join(sorted({str(x) for x in df.loc[df["trial_dir"] == tdir, "seed"]}))
        raise AnalysisError(f"{os.path.join(tdir, 'provenance.json')}: missing, but its curves.csv has "
                            f"{int((df['trial_dir'] == tdir).sum())} rows (seed {seeds}); without it the trial's "
                            f"configuration is unknown (restore it, or move the trial folder out of the sweep)")
    name = str(meta.get("name") or path.name)
    if "sweep" not in df.columns or df["sweep"].isna().all():
        df["sweep"] = name
    df["sweep"] = df["sweep"].fillna(name)
    sweep = Sweep(path=path, name=name, meta=meta, n_trial_dirs=n_trials, trials_without_curves=sorted(no_curves),
                  errored_trials=sorted(errored), provenance=prov)
    return sweep, df


def _row_place(df: pd.DataFrame, i: Any) -> tuple[str, str]:
    """(the curves.csv of row i, "at epoch E (seed S)") for an error message."""
    ep, seed = (df.at[i, c] if c in df.columns else None for c in (M.EPOCH, M.SEED))
    at = "" if ep is None or pd.isna(ep) else f" at epoch {_fmt_cell(ep)}"
    if seed is not None and not pd.isna(seed):
        at += f" (seed {_fmt_cell(seed)})"
    return os.path.join(str(df.at[i, "trial_dir"]), CURVES_FILE), at


def _fmt_cell(v: Any) -> str:
    if isinstance(v, (float, np.floating)):
        return "NaN (empty)" if math.isnan(v) else f"{v:g}"
    return str(v)


def _numeric(df: pd.DataFrame, col: str) -> pd.Series:
    """df[col] as floats; a cell that is not a number is an error naming its file, epoch and value."""
    raw = df[col]
    if pd.api.types.is_numeric_dtype(raw) or pd.api.types.is_bool_dtype(raw):
        return raw.astype(float)
    v = pd.to_numeric(raw, errors="coerce")
    bad = v.isna() & raw.notna() & (raw.astype(str).str.strip() != "")
    if bad.any():
        i = bad.idxmax()
        f, at = _row_place(df, i)
        raise AnalysisError(f"{f}: {col} = {raw[i]!r}{at} is not a number")
    return v.astype(float)


def core_s(df: pd.DataFrame) -> pd.Series:
    """Per row, the core seconds of training so far: ``cpu_time_s`` where the run recorded it, else its
    wall ``time_s`` (runs that predate cpu_time_s: the two agree on an idle machine, and wall time
    overstates the cost on a loaded one)."""
    wall = df[M.TIME_S] if M.TIME_S in df.columns else pd.Series(np.nan, index=df.index)
    return df[M.CPU_TIME_S].fillna(wall) if M.CPU_TIME_S in df.columns else wall


def check_values(df: pd.DataFrame) -> None:
    """Refuse impossible values (``BOUNDS``): raises AnalysisError naming the file, column, epoch, seed
    and value of the first one. df: the rows as read, numeric columns already floats."""
    for col in df.columns:
        if col in STRING_COLUMNS or col == "trial_dir" or not pd.api.types.is_float_dtype(df[col]):
            continue
        b = BOUNDS.get(col, Bound())
        v = df[col].to_numpy(float)
        nan = np.isnan(v)
        with np.errstate(invalid="ignore"):
            bad = (b.required & nan) | (np.isinf(v) & ~(b.inf_ok & (v > 0))) | (v < b.low) | (v > b.high)
            if b.integer:
                bad |= np.isfinite(v) & (v != np.floor(v))
        if bad.any():
            i = df.index[int(np.argmax(bad))]
            f, at = _row_place(df, i)
            if nan[int(np.argmax(bad))]:
                raise AnalysisError(f"{f}: {col} is empty{at}; every epoch of a run reports it ({b.allowed()})")
            raise AnalysisError(f"{f}: {col} = {_fmt_cell(df.at[i, col])}{at} is impossible; allowed: {b.allowed()}")
    past = df[M.EPOCH] > df["epochs_planned"]
    if past.any():
        i = past.idxmax()
        f, at = _row_place(df, i)
        raise AnalysisError(f"{f}: {M.EPOCH} = {df.at[i, M.EPOCH]:g}{at} is past epochs_planned = "
                            f"{df.at[i, 'epochs_planned']:g}")


def _normalise(df: pd.DataFrame) -> pd.DataFrame:
    for c in PROVENANCE_COLUMNS:
        if c not in df.columns:
            df[c] = np.nan
    # A blank line (every cell empty) is nothing; a row with values and no epoch is refused below.
    df = df[df.drop(columns=["trial_dir"]).notna().any(axis=1)].copy()
    for c in STRING_COLUMNS:
        df[c] = df[c].astype(object).where(df[c].notna(), "")
        df[c] = df[c].astype(str)
    for c in df.columns:
        if c not in STRING_COLUMNS and c != "trial_dir":
            df[c] = _numeric(df, c)
    check_values(df)
    for c in INT_COLUMNS:
        if c in df.columns:
            v = df[c]
            df[c] = v.astype("Int64") if v.isna().any() else v.astype(np.int64)
    # A restored trial may append an epoch again: the last row wins.
    df = df.drop_duplicates(subset=["trial_dir", "seed", M.EPOCH], keep="last")
    return df


# curves.csv columns that provenance.json records too: top level (once per trial) and per seed
# (train_configs[seed], a dotted path; cher.* only for CHER runs, fixed_lambda only with a fixed schedule).
_PROV_TOP = ("env", "method", "cher_variant", "scale", "workers")
_PROV_SEED = (("env", "env"), ("method", "method"), ("scale", "scale"), ("workers", "workers"),
              ("epochs_planned", "epochs"), ("cher_variant", "cher.variant"), ("lambda0", "cher.lambda0"),
              ("eta", "cher.eta"), ("lambda_schedule", "cher.lambda_schedule"), ("fixed_lambda", "cher.fixed_lambda"))


def _same(a: Any, b: Any) -> bool:
    if b is None or (isinstance(b, str) and b == ""):
        return a is None or (isinstance(a, str) and a == "") or (isinstance(a, float) and math.isnan(a))
    if isinstance(b, bool) or isinstance(a, bool):
        return str(a) == str(b)
    if isinstance(b, (int, float)) and not isinstance(a, str):
        try:
            return math.isclose(float(a), float(b), rel_tol=1e-9) or float(a) == float(b)
        except (TypeError, ValueError):
            return False
    return str(a) == str(b)


def _shown(v: Any) -> str:
    return "''" if v is None or (isinstance(v, str) and v == "") else _fmt_cell(v)


def check_provenance(s: Sweep, df: pd.DataFrame) -> None:
    """Every run's provenance columns in curves.csv agree with its trial's provenance.json, and every seed
    in curves.csv is one it lists: else AnalysisError naming the file, column, epoch, seed and both values.
    df: this sweep's normalised rows."""
    cols = list(dict.fromkeys(["trial_dir", M.SEED] + [c for c, _ in _PROV_SEED]))
    firsts = df.drop_duplicates(subset=cols)[cols + [M.EPOCH]]
    for vals in zip(*(firsts[c].tolist() for c in firsts.columns)):
        r = dict(zip(firsts.columns, vals))
        tdir = r["trial_dir"]
        p = s.provenance[tdir]
        pj = os.path.join(tdir, PROVENANCE_FILE)
        curves = os.path.join(tdir, CURVES_FILE)
        cfg = p["train_configs"].get(str(r[M.SEED]))
        if not isinstance(cfg, dict):
            raise AnalysisError(f"{curves}: seed {r[M.SEED]} at epoch {r[M.EPOCH]} is not "
                                f"a seed of {pj} (its train_configs: {', '.join(sorted(p['train_configs'])) or 'none'})")
        checks = [(c, p[c], c) for c in _PROV_TOP if c in p]
        cher = cfg.get("cher") if isinstance(cfg.get("cher"), dict) else {}
        for col, key in _PROV_SEED:
            section, _, name = key.rpartition(".")
            if section == "cher" and (cfg.get("method") != "cher" or
                                      (col == "fixed_lambda" and cher.get("lambda_schedule") != "fixed")):
                continue
            where = cher if section == "cher" else cfg
            if name in where:
                checks.append((col, where[name], f"train_configs.{r[M.SEED]}.{key}"))
        for col, want, key in checks:
            if not _same(r[col], want):
                raise AnalysisError(f"{curves}: {col} = {_shown(r[col])} at epoch {r[M.EPOCH]} (seed {r[M.SEED]}), "
                                    f"but {pj} has {key} = {_shown(want)}")


def _extra_config_columns(sweeps: list[Sweep], df: pd.DataFrame) -> pd.DataFrame | None:
    """Config keys (from provenance.json's train_configs, other than CONFIG_COLUMNS) that differ between
    runs of one sweep, env and method: without them runs agreeing on every CONFIG_COLUMNS value would
    wrongly be pooled as seeds of one config."""
    rows = []
    for s in sweeps:
        for tdir, p in s.provenance.items():
            for seed, cfg in (p.get("train_configs") or {}).items():
                if isinstance(cfg, dict):
                    try:
                        seed_i = int(seed)
                    except ValueError:
                        continue
                    method = cfg.get("method")
                    # Another method's section (cher.* for a HER run) changes nothing about the run.
                    flat = {k: tuple(v) if isinstance(v, list) else v for k, v in flatten(cfg).items()
                            if k not in _CONFIG_KEYS_COVERED
                            and not any(k.startswith(f"{m}.") for m in METHOD_SECTIONS if m != method)}
                    rows.append(({"trial_dir": tdir, "seed": seed_i}, flat))
    if not rows:
        return None
    # Grouped by sweep, env and method, not by every CONFIG_COLUMNS value: a switch that also moves a
    # derived column (cher.select_normalizer changes the sampler calls per epoch, so the per-call η)
    # must still show as itself, not as that column.
    group_cols = ("sweep", "env", "method")
    runs = df.drop_duplicates(list(RUN_COLUMNS))[list(RUN_COLUMNS) + list(group_cols)]
    key_of = {(r.trial_dir, int(r.seed)): tuple(getattr(r, c) for c in group_cols) for r in runs.itertuples()}
    by_group: dict[tuple, list[dict]] = {}
    for run, flat in rows:
        k = key_of.get((run["trial_dir"], run["seed"]))
        if k is not None:
            by_group.setdefault(_nan_safe(k), []).append(flat)
    varying: set[str] = set()
    for flats in by_group.values():
        if len(flats) < 2:
            continue
        keys = set().union(*flats)
        for k in keys:
            vals = {_hashable(f.get(k)) for f in flats}
            if len(vals) > 1:
                varying.add(k)
    if not varying:
        return None
    cols = sorted(varying)
    recs = [dict(run, **{c: _display_value(flat.get(c)) for c in cols}) for run, flat in rows]
    return pd.DataFrame.from_records(recs, columns=list(RUN_COLUMNS) + cols)


def _nan_safe(t: tuple) -> tuple:
    return tuple("nan" if isinstance(x, float) and math.isnan(x) else x for x in t)


def _hashable(v: Any) -> Any:
    return repr(v)


def _display_value(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"  # 715300000.0 → 7.153e+08, as the CONFIG_COLUMNS factors print
    return "" if v is None else str(v)


def load_sweeps(paths: Sequence[str | os.PathLike] | str | os.PathLike, cache: str | os.PathLike | None = None) -> Results:
    """Load one or more Tune experiment folders (finished or still running) into a ``Results``.

    A storage URI (s3://bucket/prefix/<sweep>, gs://…, file://…) is first copied to ``cache``
    (default: a temporary folder removed at exit) by ``fetch_storage``.
    Raises AnalysisError for a missing/empty/non-Tune folder, or when no trial has reported an epoch.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if any(is_uri(str(p)) for p in paths):
        if cache is None:
            cache = tempfile.mkdtemp(prefix="cher_sweep_storage_")
            atexit.register(shutil.rmtree, cache, True)
        paths = [fetch_storage(str(p), Path(cache) / f"{i}") if is_uri(str(p)) else p for i, p in enumerate(paths)]
    dirs = resolve_sweep_dirs(paths)
    sweeps, frames = [], []
    for d in dirs:
        s, df = _load_one(d)
        sweeps.append(s)
        if len(df):
            frames.append(df)
        else:
            s.warnings.append(f"{s.name}: no trial has reported an epoch yet ({s.n_trial_dirs} trial folders)")
    if not frames:
        if len(dirs) == 1:
            raise AnalysisError(f"{paths[0]}: no results yet: {sweeps[0].n_trial_dirs} trial folders, "
                                f"none with a curves.csv")
        raise AnalysisError(f"{', '.join(map(str, paths))}: no results yet (no trial has a curves.csv)")
    df = _normalise(pd.concat(frames, ignore_index=True, sort=False))
    for s in sweeps:
        if s.provenance:
            check_provenance(s, df[df["trial_dir"].isin(s.provenance.keys())])
    extra = _extra_config_columns(sweeps, df)
    extra_cols: list[str] = []
    if extra is not None:
        extra_cols = [c for c in extra.columns if c not in RUN_COLUMNS]
        extra["seed"] = extra["seed"].astype(df["seed"].dtype)
        df = df.merge(extra, on=list(RUN_COLUMNS), how="left")
        for c in extra_cols:
            df[c] = df[c].fillna("")
    order = [c for c in PROVENANCE_COLUMNS] + extra_cols + [M.EPOCH, M.ENV_STEPS]
    order = [c for c in order if c in df.columns]
    rest = [c for c in df.columns if c not in order and c != "trial_dir"]
    df = df[order + rest + ["trial_dir"]]
    df = df.sort_values(["sweep", "env", "method", "trial_dir", "seed", M.EPOCH], kind="stable").reset_index(drop=True)
    for s in sweeps:
        s.warnings.extend(sweep_warnings(s, df[df["sweep"] == s.name]))
    return Results(frame=df, sweeps=sweeps, extra_columns=extra_cols)


def run_progress(df: pd.DataFrame) -> pd.DataFrame:
    """Per run (trial_dir, seed): last epoch reached, epochs planned, finished flag."""
    g = df.groupby(list(RUN_COLUMNS), sort=False, dropna=False)
    out = g.agg(last_epoch=(M.EPOCH, "max"), epochs_planned=("epochs_planned", "max")).reset_index()
    out["finished"] = out["last_epoch"] >= out["epochs_planned"].fillna(0)
    return out


def sweep_warnings(s: Sweep, df: pd.DataFrame) -> list[str]:
    """What a reader of ``s``'s rows ``df`` should know: trials with no epoch yet, diverged or errored ones,
    unfinished runs, and seeds its provenance lists that have no row."""
    w = []
    if s.trials_without_curves:
        w.append(f"{s.name}: {len(s.trials_without_curves)} of {s.n_trial_dirs} trials have not reported an epoch "
                 f"yet (pending, running their first epoch, or failed)")
    diverged = diverged_runs(s)
    if diverged:
        w.append(f"{s.name}: {len(diverged)} runs diverged (their trials stopped; not retried): " + "; ".join(
            f"{Path(d['trial_dir']).name} seed {d['seed']} at epoch {d['epoch']}" for d in diverged[:5])
                 + (" …" if len(diverged) > 5 else ""))
    if s.errored_trials:
        w.append(f"{s.name}: {len(s.errored_trials)} trials have an error.txt (failed at least once): "
                 f"{', '.join(s.errored_trials[:3])}{' …' if len(s.errored_trials) > 3 else ''}")
    if not len(df):
        return w
    prog = run_progress(df)
    un = prog[~prog["finished"]]
    if len(un):
        w.append(f"{s.name}: {len(un)} of {len(prog)} runs (trial × seed) unfinished, at epoch "
                 f"{int(un['last_epoch'].min())}–{int(un['last_epoch'].max())} of "
                 f"{int(un['epochs_planned'].max()) if un['epochs_planned'].notna().any() else '?'}; "
                 f"tables use the epochs every seed of a configuration reached")
    # Seeds listed in provenance but absent from curves.csv.
    missing = 0
    have = set(zip(prog["trial_dir"], prog["seed"].astype(int)))
    for tdir, p in s.provenance.items():
        for seed in p.get("seeds") or []:
            try:
                if (tdir, int(seed)) not in have:
                    missing += 1
            except (TypeError, ValueError):
                pass
    if missing:
        w.append(f"{s.name}: {missing} seeds listed in provenance.json have no epoch in curves.csv yet")
    return w


def diverged_runs(s: Sweep) -> list[dict[str, Any]]:
    """The seeds whose training diverged (provenance.json's "diverged"): trial_dir, seed, epoch, reason."""
    out = []
    for tdir, p in sorted(s.provenance.items()):
        for d in p.get("diverged") or []:
            if isinstance(d, dict):
                out.append({"trial_dir": tdir, "seed": d.get("seed"), "epoch": d.get("epoch"),
                            "reason": d.get("reason", "")})
    return out


# --------------------------------------------------------------------------------------
# selection snapshots


def snapshot_files(trial_dir: str | os.PathLike, seed: int) -> dict[int, Path]:
    """epoch → path of ``<trial_dir>/seed_<seed>/selection_snapshots/epoch_XXX.npz``."""
    d = Path(trial_dir) / f"seed_{int(seed)}" / "selection_snapshots"
    out = {}
    if d.is_dir():
        for p in d.glob("epoch_*.npz"):
            try:
                out[int(p.stem.split("_", 1)[1])] = p
            except ValueError:
                continue
    return dict(sorted(out.items()))


def load_snapshot(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """{epoch: int, candidates: (C, dg) float, selected: (C,) bool, desired: (C, dg) float}."""
    with np.load(path) as z:
        snap = {k: z[k] for k in ("candidates", "selected", "desired")}
        snap["epoch"] = int(z["epoch"]) if "epoch" in z.files else int(Path(path).stem.split("_")[1])
    snap["selected"] = snap["selected"].astype(bool)
    return snap


def iter_snapshot_runs(df: pd.DataFrame) -> Iterable[tuple[pd.Series, dict[int, Path]]]:
    """(first row of a run, its snapshot files) for every run of df that saved snapshots."""
    runs = df.drop_duplicates(list(RUN_COLUMNS))
    for _, row in runs.iterrows():
        files = snapshot_files(row["trial_dir"], row["seed"])
        if files:
            yield row, files
