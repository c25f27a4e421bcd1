"""The Ray Tune adapter: one Tune trial = one configuration trained on one seed or a seed group.

    config (from sweep.build_tuner's param_space)
      sweep, scale      the sweep's name and budget preset
      base, overrides   nested training-config dicts: the spec's ``base`` and the ``--set`` values
      point             flat dotted keys → values: one grid point, or Optuna's suggestion
      seed | seeds      one seed (grid trials) or the seed group (Optuna trials)

Seed groups (Optuna): one Learner per seed, stepped in lockstep, one epoch each in turn. Each
epoch reports the seed *median* of every metric to Tune (plus ``seed_min/…``, ``seed_max/…``
for the success rates), so ASHA / median pruning and Optuna's objective act on the median,
never on one lucky seed. A grid trial is the same code with a group of one.

Per trial, in the trial's working directory (synced to ``<storage>/<sweep>/<trial>/`` on
every checkpoint, from any node, through ``SyncConfig(sync_artifacts=True)``):
  curves.csv        one row per (seed, epoch): provenance columns, then every metric
  provenance.json   scale, workers, cher variant, seeds, every seed's full TrainConfig, versions
  seed_<s>/selection_snapshots/epoch_XXX.npz   (cfg.snapshot_epochs)

A checkpoint per epoch (or per ``checkpoint_every`` epochs, and always the last) holds every seed's
whole learner state and the curve rows so far; on
restore, curves.csv is rewritten from those rows, so no epoch is lost or duplicated.

Also here: the driver-side loggers that keep progress.csv / result.json free of duplicated
epochs after a resume (they must be importable at module level: Tune pickles its callbacks).
"""

from __future__ import annotations

import csv
import hashlib
import json
import logging
import math
import os
import platform
import tempfile
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import torch
from ray import tune
from ray.tune.logger import CSVLoggerCallback, JsonLoggerCallback

from . import __version__
from . import checkpoints as CK
from . import metrics as M
from .config import TrainConfig
from .sweep import train_dict
from .train import Learner, train_epoch

CHECKPOINT_FORMAT = 2  # 2: replay in incremental chunks (cher_sweep.checkpoints)
CURVES_FILE = "curves.csv"
PROVENANCE_FILE = "provenance.json"

# Provenance columns of curves.csv, in this order (the analysis contract).
PROVENANCE_COLUMNS = ("sweep", "trial_id", "group_id", "env", "method", "cher_variant", "lambda0", "eta",
                      "fixed_lambda", "lambda_schedule", "seed", "scale", "workers", "epochs_planned")
# Metric names of cher_sweep.metrics, in definition order, less the provenance names.
_PROVENANCE_NAMES = {M.SCALE, M.WORKERS, M.METHOD, M.ENV, M.SEED, M.CHER_VARIANT}
METRIC_COLUMNS = tuple(v for k, v in vars(M).items()
                       if k.isupper() and isinstance(v, str) and v not in _PROVENANCE_NAMES)
# Metrics whose seed spread is reported next to the median.
SPREAD_METRICS = (M.TEST_SUCCESS, M.TRAIN_SUCCESS, M.TEST_MEAN_Q)


# --------------------------------------------------------------------------------------
# configuration


def trial_seeds(config: Mapping) -> list[int]:
    return [int(s) for s in config["seeds"]] if "seeds" in config else [int(config["seed"])]


def trial_configs(config: Mapping) -> list[TrainConfig]:
    return [TrainConfig.from_dict(train_dict(config["base"], config["point"], config.get("overrides", {}),
                                             config["scale"], s), source="trial config")
            for s in trial_seeds(config)]


def group_id(cfg: TrainConfig) -> str:
    """Identifies a configuration: the same for every seed of it (a hash of the config without seed)."""
    d = cfg.to_dict()
    d.pop("seed")
    blob = json.dumps(d, sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def provenance_columns(cfg: TrainConfig, sweep: str, trial_id: str) -> dict[str, Any]:
    cher = cfg.method == "cher"
    return {
        "sweep": sweep, "trial_id": trial_id, "group_id": group_id(cfg), "env": cfg.env, "method": cfg.method,
        "cher_variant": cfg.cher.variant if cher else "",
        "lambda0": cfg.cher.lambda0 if cher else "",
        "eta": cfg.cher.eta if cher else "",
        "fixed_lambda": cfg.cher.fixed_lambda if cher and cfg.cher.lambda_schedule == "fixed" else "",
        "lambda_schedule": cfg.cher.lambda_schedule if cher else "",
        "seed": cfg.seed, "scale": cfg.scale, "workers": cfg.workers, "epochs_planned": cfg.epochs,
    }


def versions() -> dict[str, str]:
    import gymnasium_robotics
    import mujoco
    import ray
    return {"python": platform.python_version(), "torch": torch.__version__, "ray": ray.__version__,
            "gymnasium_robotics": gymnasium_robotics.__version__, "mujoco": mujoco.__version__,
            "numpy": np.__version__, "cher_sweep": __version__}


def trial_dirname(trial) -> str:
    """Short, readable trial folder names: <method>_<env>_<seed(s)>_<trial id>."""
    c = trial.config
    try:
        d = train_dict(c["base"], c["point"], c.get("overrides", {}), c["scale"], 0)
        env = str(d.get("env", TrainConfig.env)).replace("HandManipulate", "").split("-")[0]
        method = str(d.get("method", TrainConfig.method))
        seeds = "s" + "-".join(str(s) for s in trial_seeds(c))
        name = f"{method}_{env}_{seeds}_{trial.trial_id}"
    except Exception:  # unresolved config: fall back on the id alone
        name = f"trial_{trial.trial_id}"
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in name)


# --------------------------------------------------------------------------------------
# files


def artifact_dir() -> Path:
    """The trial's working directory: Tune chdirs there and syncs it to the trial's storage folder
    on every checkpoint (SyncConfig(sync_artifacts=True)), from whichever node runs the trial.
    If RAY_CHDIR_TO_TRIAL_DIR=0 turns the chdir off, fall back on the driver-side trial dir."""
    if os.environ.get("RAY_CHDIR_TO_TRIAL_DIR", "1") == "0":
        return Path(tune.get_context().get_trial_dir())
    return Path.cwd()


def _cell(v: Any) -> Any:
    if v is None:
        return ""
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return v


def write_curves(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rewrite curves.csv atomically: header once, one row per (seed, epoch)."""
    extra = sorted({k for r in rows for k in r} - set(PROVENANCE_COLUMNS) - set(METRIC_COLUMNS))
    cols = list(PROVENANCE_COLUMNS) + list(METRIC_COLUMNS) + extra
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(v) for k, v in r.items()})
    os.replace(tmp, path)


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(obj, indent=2, sort_keys=True, default=str))
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------
# seed-group aggregation


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def aggregate(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-seed epoch results → one flat dict: the seed median of every numeric metric
    (values equal over seeds, like epoch, are kept as they are), plus seed_min/ and seed_max/
    of SPREAD_METRICS."""
    keys: list[str] = []
    for r in results:
        keys += [k for k in r if k not in keys]
    out: dict[str, Any] = {}
    for k in keys:
        vals = [r[k] for r in results if k in r]
        if all(_is_number(v) for v in vals):
            out[k] = vals[0] if all(v == vals[0] for v in vals) else float(np.median(vals))
            if k in SPREAD_METRICS:
                out[f"seed_min/{k}"] = float(np.min(vals))
                out[f"seed_max/{k}"] = float(np.max(vals))
        else:
            out[k] = vals[0]
    return out


# --------------------------------------------------------------------------------------
# the trainable


def replay_storage():
    """(storage filesystem, the trial's folder in it): where the replay chunks of every checkpoint
    live (<trial>/replay/). Written through the storage filesystem itself, from whichever node runs
    the trial (only a Checkpoint's folder and this reach s3:// from a worker node), and outside the
    checkpoint folders, which Tune deletes (num_to_keep) while newer checkpoints still need their chunks.
    get_storage() is Ray's DeveloperAPI for exactly this."""
    st = tune.get_context().get_storage()
    return st.storage_filesystem, st.trial_fs_path


class InjectedFailure(RuntimeError):
    """Raised once by config['_fail_at_epoch'] (tests of the retry path)."""


def train_trial(config: dict) -> None:
    """Tune function trainable: config → Learners (one per seed) → per-epoch report + checkpoint."""
    # One "Checkpoint successfully created" line per trial and epoch would drown the progress table.
    logging.getLogger("ray.train._internal.storage").setLevel(logging.WARNING)
    ctx = tune.get_context()
    trial_id = ctx.get_trial_id()
    sweep = str(config.get("sweep", ""))
    out = artifact_dir()
    out.mkdir(parents=True, exist_ok=True)
    seeds = trial_seeds(config)
    cfgs = trial_configs(config)
    learners = [Learner(c) for c in cfgs]
    rows: list[dict[str, Any]] = []

    ckpt = tune.get_checkpoint()
    state = None
    if ckpt is not None:
        with ckpt.as_directory() as d:
            state = CK.load_checkpoint(d, *replay_storage())
        # Format 1 (whole buffers in state.pt) still restores; the next save starts a chunk chain.
        if state.get("format") not in (1, CHECKPOINT_FORMAT) or list(state["seeds"]) != seeds:
            raise RuntimeError(f"checkpoint of trial {trial_id} does not match this trial "
                               f"(format {state.get('format')}, seeds {state.get('seeds')} vs {seeds})")
        for learner, s in zip(learners, state["learners"]):
            learner.load_state_dict(s)
        # Rows of epochs after the restored one (written before the failure) go away.
        restored = learners[0].epoch
        rows = [r for r in state["curves"] if r[M.EPOCH] <= restored]
    write_curves(out / CURVES_FILE, rows)
    replay = CK.ReplayCheckpointer(*replay_storage(), restored=state)

    prov = [provenance_columns(c, sweep, trial_id) for c in cfgs]
    c0 = cfgs[0]
    cher_variant = c0.cher.variant if c0.method == "cher" else ""
    _write_json(out / PROVENANCE_FILE, {
        "sweep": sweep, "trial_id": trial_id, "group_id": prov[0]["group_id"], "scale": c0.scale,
        "workers": c0.workers, "cher_variant": cher_variant, "env": c0.env, "method": c0.method,
        "seeds": seeds, "train_configs": {str(c.seed): c.to_dict() for c in cfgs}, "versions": versions(),
    })
    tags = {"sweep": sweep, "group_id": prov[0]["group_id"], M.ENV: c0.env, M.METHOD: c0.method,
            M.CHER_VARIANT: cher_variant, M.SCALE: c0.scale, M.WORKERS: c0.workers,
            "seeds": ",".join(map(str, seeds)), "n_seeds": len(seeds), "epochs_planned": c0.epochs}
    if len(seeds) == 1:
        tags[M.SEED] = seeds[0]

    fail_at = config.get("_fail_at_epoch")
    # A checkpoint holds the replay buffers, so at paper scale a spec may thin them out; a failure
    # then retrains the epochs since the last one (their rows are dropped on restore).
    every = int(config.get("checkpoint_every", 1))
    while learners[0].epoch < c0.epochs:
        results = [train_epoch(learner, out / f"seed_{s}") for learner, s in zip(learners, seeds)]
        rows += [{**p, **r} for p, r in zip(prov, results)]
        write_curves(out / CURVES_FILE, rows)
        epoch = learners[0].epoch
        if fail_at is not None and epoch == int(fail_at) and not (out / ".failed_once").exists():
            (out / ".failed_once").touch()
            raise InjectedFailure(f"injected failure at epoch {epoch}")
        report = {**aggregate(results), **tags}
        if epoch % every and epoch < c0.epochs:
            tune.report(report)
            continue
        with tempfile.TemporaryDirectory() as tmp:
            replay.save(tmp, learners, {"format": CHECKPOINT_FORMAT, "seeds": seeds, "epoch": epoch, "curves": rows})
            tune.report(report, checkpoint=tune.Checkpoint.from_directory(tmp))


# --------------------------------------------------------------------------------------
# driver-side loggers that survive a resume


def _cutoff(result: Mapping) -> tuple[str, Any]:
    """The column that orders a trial's results, and the new result's value of it."""
    key = M.EPOCH if M.EPOCH in result else "training_iteration"
    return key, result.get(key)


def _before(row_value: Any, cutoff: Any) -> bool:
    try:
        return float(row_value) < float(cutoff)
    except (TypeError, ValueError):
        return True


class _RetryAware:
    """A trial retried in this session restarts from its last checkpoint, which is older than its
    last reported epoch when checkpoint_every > 1: treat its next result like a resumed trial's."""

    _fresh: dict

    def on_trial_recover(self, iteration: int, trials, trial, **info):
        self._fresh[trial] = True


class ResumableCSVLogger(_RetryAware, CSVLoggerCallback):
    """progress.csv, minus duplicated epochs after a resume.

    After a driver crash, Tune restores a trial from the checkpoint named in its last experiment
    snapshot, which can be older than the rows already written. On a trial's first result in
    this session, rows whose epoch is ≥ the new result's are dropped; later rows keep the file's
    existing header so columns stay aligned.
    """

    def __init__(self):
        super().__init__()
        self._fresh: dict = {}

    def _setup_trial(self, trial):
        super()._setup_trial(trial)
        self._fresh[trial] = True

    def log_trial_result(self, iteration: int, trial, result: dict):
        if trial not in self._trial_files:
            self._setup_trial(trial)
        if self._fresh.pop(trial, False):
            path = Path(trial.local_path, "progress.csv")
            if path.exists() and path.stat().st_size > 0:
                self._trial_files[trial].close()
                with open(path, newline="") as f:
                    reader = csv.DictReader(f)
                    header = reader.fieldnames or []
                    key, cutoff = _cutoff(result)
                    keep = [r for r in reader if key not in r or _before(r[key], cutoff)]
                with open(path, "w", newline="") as f:
                    w = csv.DictWriter(f, header, extrasaction="ignore")
                    w.writeheader()
                    w.writerows(keep)
                fh = path.open("at")
                self._trial_files[trial] = fh
                self._trial_continue[trial] = True
                self._trial_csv[trial] = csv.DictWriter(fh, header, extrasaction="ignore")
        super().log_trial_result(iteration, trial, result)


class ResumableJsonLogger(_RetryAware, JsonLoggerCallback):
    """result.json, minus duplicated epochs after a resume (see ResumableCSVLogger)."""

    def __init__(self):
        super().__init__()
        self._fresh: dict = {}

    def log_trial_start(self, trial):
        super().log_trial_start(trial)
        self._fresh[trial] = True

    def log_trial_result(self, iteration: int, trial, result: dict):
        if trial not in self._trial_files:
            self.log_trial_start(trial)
        if self._fresh.pop(trial, False):
            path = Path(trial.local_path, "result.json")
            if path.exists() and path.stat().st_size > 0:
                self._trial_files[trial].close()
                key, cutoff = _cutoff(result)
                keep = []
                for line in path.read_text().splitlines():
                    try:
                        r = json.loads(line)
                    except json.JSONDecodeError:
                        continue  # a line cut short by a crash
                    if _before(r.get(key), cutoff):
                        keep.append(line)
                path.write_text("".join(line + "\n" for line in keep))
                self._trial_files[trial] = path.open("at")
        super().log_trial_result(iteration, trial, result)
