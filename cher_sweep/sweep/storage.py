"""Where a sweep lives: local paths and storage URIs, sweep.json, package versions.

No Ray: pyarrow's filesystems (a Ray Tune dependency) reach local disks and s3://, gs:// alike.
"""

from __future__ import annotations

import platform
import time
from pathlib import Path
from typing import Any

from .spec import SweepSpec
from ..cli import folder_refusal
from ..layout import LOCK_FILE, PARAMS_FILE, SWEEP_FILE, is_sweep_folder
from ..metrics import to_json
from ..uri import is_uri, join, redact, split_query


# The lock a driver holds in its sweep folder (cher_sweep.sweep.driver_lock): not part of the sweep.

def resolve_storage(storage: str | None) -> str:
    """A local path (made absolute; Tune requires it) or a URI Tune accepts (s3://, gs://, file://)."""
    storage = storage or "results"
    if is_uri(storage):
        base, query = split_query(storage)
        return base.rstrip("/") + query
    return str(Path(storage).expanduser().resolve())


def experiment_path(storage: str, name: str) -> str:
    """<storage>/<name>, the name joined on the URI's path, before its query (?endpoint_override=…)."""
    return join(storage, name)


def _fs(uri_or_path: str):
    """(pyarrow filesystem, path) for a local path or a storage URI; BadStorage for a URI pyarrow does
    not open, its message redacted (pyarrow's own quotes the URI, credentials and all)."""
    import pyarrow.fs  # noqa: PLC0415  (a Ray Tune dependency)
    if not is_uri(uri_or_path):
        return pyarrow.fs.LocalFileSystem(), uri_or_path
    try:
        return pyarrow.fs.FileSystem.from_uri(uri_or_path)
    except (OSError, ValueError) as e:  # ArrowInvalid is a ValueError: a syntax error, an unknown query key
        raise BadStorage(redact(f"--storage {uri_or_path}: {str(e).strip().splitlines()[0]}; allowed: a local "
                                "path, or a URI pyarrow opens (s3://BUCKET/PREFIX?endpoint_override=HOST:PORT"
                                "&scheme=http; credentials in the environment, docs/cluster.md)")) from None


def check_storage(storage: str) -> None:
    """Raise BadStorage unless pyarrow opens ``storage``, or, a local path, it is a folder this user can make
    or write (checked without creating it)."""
    check_local_storage(storage)
    _fs(storage)


def check_local_storage(storage: str) -> None:
    """check_storage without opening a URI (pyarrow resolves an s3:// bucket's region over the network):
    a local path must be a folder this user can make or write."""
    if not is_uri(storage) and (refusal := folder_refusal("--storage", storage)):
        raise BadStorage(refusal)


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

    from .. import __version__  # noqa: PLC0415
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
    path = join(experiment_path(storage, spec.name), SWEEP_FILE)
    write_text(path, to_json(sweep_record(spec), indent=2) + "\n")
    return path


# --------------------------------------------------------------------------------------
# a new sweep's folder


class FolderRefused(Exception):
    """<storage>/<name> cannot take a new sweep (FolderInUse, NotASweepFolder)."""


class FolderInUse(FolderRefused):
    """<storage>/<name> already holds a sweep and neither --resume nor --overwrite was given."""


class NotASweepFolder(FolderRefused):
    """<storage>/<name> holds files, but no sweep: neither written into nor deleted."""


class BadStorage(FolderRefused):
    """--storage is a URI that pyarrow does not open (the message is redacted)."""




def _listing(exp: str) -> list | None:
    """The entries of ``exp`` less the driver lock (cher_sweep.sweep.driver_lock), or None if it does not exist."""
    import pyarrow.fs  # noqa: PLC0415
    fs, path = _fs(exp)
    info = fs.get_file_info(path)
    if info.type == pyarrow.fs.FileType.NotFound:
        return None
    if info.type != pyarrow.fs.FileType.Directory:
        return [info]
    return [i for i in fs.get_file_info(pyarrow.fs.FileSelector(path)) if i.base_name != LOCK_FILE]


def holds_sweep(exp: str) -> bool:
    """Whether a folder holds (part of) a sweep: our sweep.json, Tune's experiment files, or a
    Tune trial folder (its params.json)."""
    import pyarrow.fs  # noqa: PLC0415
    entries = _listing(exp) or []
    fs, _ = _fs(exp)
    return is_sweep_folder((i.base_name for i in entries if i.type == pyarrow.fs.FileType.File),
                           lambda: any(i.type == pyarrow.fs.FileType.Directory and fs.get_file_info(
                               f"{i.path}/{PARAMS_FILE}").type == pyarrow.fs.FileType.File for i in entries))


def refuse_foreign(exp: str, overwrite: bool) -> None:
    """Raise NotASweepFolder if ``exp`` holds files but no sweep: a new sweep neither writes into
    such a folder nor, with ``overwrite``, deletes it. Changes nothing."""
    if _listing(exp) and not holds_sweep(exp):
        raise NotASweepFolder(
            f"{exp} holds no sweep (no sweep.json, no Tune state): --overwrite deletes only a sweep's folder; "
            "pick another name or --storage" if overwrite else
            f"{exp} exists and holds no sweep (no sweep.json, no Tune state): a new sweep does not write into "
            "it; pick another name or --storage")


def check_new(exp: str, overwrite: bool) -> None:
    """Whether ``exp`` may take a new sweep, changing nothing: absent or empty, or a sweep with
    ``overwrite``. Anything else raises FolderRefused with the one-line reason."""
    refuse_foreign(exp, overwrite)
    if not overwrite and _listing(exp):
        raise FolderInUse(f"{exp} already holds a sweep; pass --resume to continue it or --overwrite to start again")


def prepare_new(exp: str, overwrite: bool) -> None:
    """Make ``exp`` ready for a new sweep (check_new's rules); ``overwrite`` deletes a sweep's
    folder's contents so the sweep starts clean: everything but the driver lock, which the caller
    holds (cher_sweep.sweep.driver_lock)."""
    check_new(exp, overwrite)
    if overwrite:
        import pyarrow.fs  # noqa: PLC0415
        fs, _ = _fs(exp)
        for i in _listing(exp) or []:
            if i.type == pyarrow.fs.FileType.Directory:
                fs.delete_dir(i.path)
            else:
                fs.delete_file(i.path)
