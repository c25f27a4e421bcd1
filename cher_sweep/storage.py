"""Where a sweep lives: local paths and storage URIs, sweep.json, package versions.

No Ray: pyarrow's filesystems (a Ray Tune dependency) reach local disks and s3://, gs:// alike.
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path
from typing import Any, Mapping

from .spec import SweepSpec
from .uri import join, split_query


def resolve_storage(storage: str | None) -> str:
    """A local path (made absolute; Tune requires it) or a URI Tune accepts (s3://, gs://, file://)."""
    storage = storage or "results"
    if "://" in storage:
        base, query = split_query(storage)
        return base.rstrip("/") + query
    return str(Path(storage).expanduser().resolve())


def experiment_path(storage: str, name: str) -> str:
    """<storage>/<name>, the name joined on the URI's path, before its query (?endpoint_override=…)."""
    return join(storage, name)


def _fs(uri_or_path: str):
    """(pyarrow filesystem, path) for a local path or a storage URI."""
    import pyarrow.fs  # noqa: PLC0415  (a Ray Tune dependency)
    if "://" not in uri_or_path:
        return pyarrow.fs.LocalFileSystem(), uri_or_path
    return pyarrow.fs.FileSystem.from_uri(uri_or_path)


def write_text(uri_or_path: str, text: str) -> None:
    fs, path = _fs(uri_or_path)
    fs.create_dir(path.rsplit("/", 1)[0], recursive=True)
    with fs.open_output_stream(path) as f:
        f.write(text.encode())


def exists(uri_or_path: str) -> bool:
    import pyarrow.fs  # noqa: PLC0415
    fs, path = _fs(uri_or_path)
    return fs.get_file_info(path).type != pyarrow.fs.FileType.NotFound


def remove_tree(uri_or_path: str) -> None:
    fs, path = _fs(uri_or_path)
    fs.delete_dir(path)


def _git_commit() -> str:
    import subprocess  # noqa: PLC0415
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def versions() -> dict[str, str]:
    """The package versions a result depends on, from the installed distributions (imports none of them)."""
    from importlib import metadata  # noqa: PLC0415

    from . import __version__  # noqa: PLC0415
    out = {"python": platform.python_version()}
    for name, dist in (("torch", "torch"), ("ray", "ray"), ("gymnasium_robotics", "gymnasium-robotics"),
                       ("mujoco", "mujoco"), ("numpy", "numpy")):
        try:
            out[name] = metadata.version(dist)
        except metadata.PackageNotFoundError:
            out[name] = ""
    out["cher_sweep"] = __version__
    return out


def sweep_record(spec: SweepSpec) -> dict[str, Any]:
    """The content of <storage>/<name>/sweep.json (the analysis contract)."""
    return {"name": spec.name, "description": spec.description, "scale": spec.scale, "spec_file": spec.spec_file,
            "spec": spec.raw, "overrides": spec.overrides, "versions": versions(), "git_commit": _git_commit(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def write_sweep_json(spec: SweepSpec, storage: str) -> str:
    path = join(experiment_path(storage, spec.name), "sweep.json")
    write_text(path, to_json(sweep_record(spec), indent=2) + "\n")
    return path


# --------------------------------------------------------------------------------------
# strict JSON: λ = ∞ (cher.fixed_lambda: inf) is a legal value, and JSON has no spelling for it


def strict(obj: Any) -> Any:
    """±inf → the strings "inf" / "-inf" (TrainConfig.from_dict and from_strict read them back), NaN → null,
    recursively, so that jq and JavaScript accept the file."""
    if isinstance(obj, float):
        if math.isnan(obj):
            return None
        if math.isinf(obj):
            return "inf" if obj > 0 else "-inf"
        return obj
    if isinstance(obj, Mapping):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    return obj


def from_strict(obj: Any) -> Any:
    """The inverse of ``strict`` for ±inf: "inf" / "-inf" strings → floats, recursively."""
    if isinstance(obj, str) and obj in ("inf", "-inf"):
        return float(obj)
    if isinstance(obj, Mapping):
        return {k: from_strict(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [from_strict(v) for v in obj]
    return obj


def to_json(obj: Any, **kw) -> str:
    return json.dumps(strict(obj), allow_nan=False, default=str, **kw)


# --------------------------------------------------------------------------------------
# a new sweep's folder


class FolderInUse(Exception):
    """<storage>/<name> already holds a sweep and neither --resume nor --overwrite was given."""


def holds_sweep(exp: str) -> bool:
    """Whether a folder holds (part of) a sweep: our sweep.json or any of Tune's experiment files."""
    if not exists(exp):
        return False
    fs, path = _fs(exp)
    import pyarrow.fs  # noqa: PLC0415
    names = [i.base_name for i in fs.get_file_info(pyarrow.fs.FileSelector(path))]
    return any(n == "sweep.json" or n == "tuner.pkl" or n.startswith("experiment_state") for n in names)


def prepare_new(exp: str, overwrite: bool) -> None:
    """Make ``exp`` ready for a new sweep: refuse a folder that holds one (FolderInUse) unless
    ``overwrite``, which deletes the folder, whatever it holds, so the sweep starts clean."""
    if overwrite:
        if exists(exp):
            remove_tree(exp)
    elif holds_sweep(exp):
        raise FolderInUse(f"{exp} already holds a sweep; pass --resume to continue it or --overwrite to start again")
