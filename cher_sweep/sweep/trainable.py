"""The Ray Tune adapter: one Tune trial = one configuration trained on one seed or a seed group.

    config (from cher_sweep.sweep.tuner.param_space)
      sweep, scale      the sweep's name and budget preset
      base, overrides   nested training-config dicts: the spec's ``base`` and the ``--set`` values
      point             flat dotted keys → values: one grid point, or Optuna's suggestion
      seed | seeds      one seed (grid trials) or the seed group (Optuna trials)
      objective         the search's metric (Optuna trials): NaN in a diverged trial's last result
      checkpoint_every  epochs between checkpoints

Seed groups (Optuna): one Learner per seed, stepped in lockstep, one epoch each in turn. Each
epoch reports the seed *median* of every metric to Tune (cher_sweep.sweep.seed_groups.aggregate)
(plus ``seed_min/…``, ``seed_max/…`` for the success rates), so ASHA / median pruning and Optuna's objective act on the median,
never on one lucky seed. A grid trial is the same code with a group of one.

Per trial, in the trial's working directory (synced to ``<storage>/<sweep>/<trial>/`` on
every checkpoint and at the trial's end, from any node, through ``SyncConfig(sync_artifacts=True)``):
  curves.csv        one row per (seed, epoch): provenance columns, then every metric
  provenance.json   scale, workers, cher variant, seeds, every seed's full TrainConfig, versions,
                    diverged seeds (strict JSON: λ = ∞ as "inf")
  seed_<s>/selection_snapshots/epoch_XXX.npz   (cfg.snapshot_epochs)

A checkpoint per epoch (or per ``checkpoint_every`` epochs, and always the last) holds every seed's
whole learner state and the curve rows so far (save_state / restore_state); on restore,
curves.csv is rewritten from those rows, so no epoch is lost or duplicated.

curves.csv and provenance.json are the authoritative record of a trial. Tune's own progress.csv and
result.json are left as Tune writes them: after a retry or a resume they may repeat the epochs
since the restored checkpoint (read them with the last row per epoch winning, as analysis does).

A TrainingError (non-finite values: the run diverged) ends the trial, once: its last result says
``diverged: True`` with the reason, provenance.json lists the seed, and the trial ends as finished,
so neither Tune's retries nor ``--resume`` trains it again (a resumed run is bit-exact and would
diverge at the same epoch). A checkpoint that cannot be read (cher_sweep.sweep.checkpoints.CheckpointError:
corrupt, or a state.pt that is no checkpoint) fails the trial without a retry, since every retry
would restore the same file. Any other exception is a real failure: Tune retries it from the last
checkpoint, up to the spec's max_failures.
"""

from __future__ import annotations

import csv
import logging
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Mapping

from ray import tune

from . import checkpoints as CK
from .. import metrics as M
from ..config import TrainConfig, group_id, train_dict
from .seed_groups import aggregate
from ..layout import CURVES_FILE, PROVENANCE_FILE
from ..metrics import strict, to_json
from .storage import versions
from ..learner.train import Learner, TrainingError, machine, train_epoch

CHECKPOINT_FORMAT = 2  # 2: replay in incremental chunks (cher_sweep.sweep.checkpoints)

PROVENANCE_COLUMNS = M.PROVENANCE_COLUMNS
# Metric names of cher_sweep.metrics, in definition order, less the provenance names.
_PROVENANCE_NAMES = {M.SCALE, M.WORKERS, M.METHOD, M.ENV, M.SEED, M.CHER_VARIANT}
METRIC_COLUMNS = tuple(v for k, v in vars(M).items()
                       if k.isupper() and isinstance(v, str) and v not in _PROVENANCE_NAMES)
# The last result of a diverged trial says so (DIVERGED), why, and which seed.
DIVERGED, DIVERGED_REASON, DIVERGED_SEED = "diverged", "diverged_reason", "diverged_seed"
# A trial whose checkpoint cannot be read reports this (the reason) once, then fails, unretried.
CHECKPOINT_ERROR = "checkpoint_error"
# A trial whose own code raised (the same config and seed would raise again) reports this once, then
# fails, unretried; a transient fault (I/O, memory, Ray's own, a node lost) is retried from its checkpoint.
FATAL_ERROR = "fatal_error"


def transient(e: BaseException) -> bool:
    """Whether a trial's exception may pass on a retry: I/O (storage, disk), memory, or Ray's own."""
    from ray.exceptions import RayError  # noqa: PLC0415
    return isinstance(e, (OSError, MemoryError, RayError))


# --------------------------------------------------------------------------------------
# configuration


def trial_seeds(config: Mapping) -> list[int]:
    return [int(s) for s in config["seeds"]] if "seeds" in config else [int(config["seed"])]


def trial_configs(config: Mapping) -> list[TrainConfig]:
    return [TrainConfig.from_dict(train_dict(config["base"], config["point"], config.get("overrides", {}),
                                             config["scale"], s), source="trial config")
            for s in trial_seeds(config)]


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


def write_curves(path: Path, rows: list[dict[str, Any]]) -> None:
    """Rewrite curves.csv atomically: header once, one row per (seed, epoch)."""
    extra = sorted({k for r in rows for k in r} - set(PROVENANCE_COLUMNS) - set(METRIC_COLUMNS))
    cols = list(PROVENANCE_COLUMNS) + list(METRIC_COLUMNS) + extra
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, cols, restval="")
        w.writeheader()
        for r in rows:
            w.writerow({k: M.csv_cell(v) for k, v in r.items()})
    os.replace(tmp, path)


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(to_json(obj, indent=2, sort_keys=True))
    os.replace(tmp, path)


# --------------------------------------------------------------------------------------
# checkpoints: the trial's whole state in one directory (every seed's learner and the curve rows)


def save_state(directory: Path, learners: list[Learner], seeds: list[int], rows: list[dict[str, Any]],
               replay: CK.ReplayCheckpointer) -> None:
    """Write the trial's state into ``directory`` (Tune then persists it as a checkpoint); the replay
    episodes new since the last checkpoint go to ``replay``'s chunks (cher_sweep.sweep.checkpoints)."""
    replay.save(str(directory), learners, {"format": CHECKPOINT_FORMAT, "seeds": seeds,
                                           "epoch": learners[0].epoch, "curves": rows})


def restore_state(directory: Path, learners: list[Learner], seeds: list[int],
                  trial_id: str, stored: str | None = None) -> tuple[list[dict[str, Any]], dict]:
    """Load ``save_state``'s directory into ``learners``; returns the curve rows up to the restored
    epoch and the loaded state (the next ReplayCheckpointer continues its chunk chain).
    stored: the checkpoint's folder in storage, which errors name (``directory`` may be a download).
    Raises CheckpointError (one line naming the file) for anything that is not this trial's checkpoint."""
    path = f"{(stored or str(directory)).rstrip('/')}/{CK.STATE_FILE}"
    try:
        state = CK.load_checkpoint(str(directory), *replay_storage())
    except CK.CheckpointError as e:
        # The downloaded copy's temporary path means nothing to the user; the stored file does.
        raise CK.CheckpointError(str(e).replace(str(Path(directory) / CK.STATE_FILE), path)) from None
    # Format 1 (whole buffers in state.pt) still restores; the next save starts a chunk chain.
    if state.get("format") not in (1, CHECKPOINT_FORMAT) or list(state.get("seeds") or []) != seeds:
        raise CK.CheckpointError(f"{path}: not a checkpoint of trial {trial_id} (format {state.get('format')}, "
                                 f"seeds {state.get('seeds')} vs {seeds})")
    try:
        for learner, s in zip(learners, state["learners"], strict=True):
            learner.load_state_dict(s)
        # Rows of epochs after the restored one (written before a failure) go away.
        return [r for r in state["curves"] if r[M.EPOCH] <= learners[0].epoch], state
    except (KeyError, TypeError, ValueError, IndexError, AttributeError, RuntimeError) as e:
        raise CK.CheckpointError(f"{path}: not a valid checkpoint of this trial: {type(e).__name__}: "
                                 f"{str(e).splitlines()[0][:200] if str(e) else ''}") from None


def replay_storage():
    """(storage filesystem, the trial's folder in it): where the replay chunks of every checkpoint
    live (<trial>/replay/). Written through the storage filesystem itself, from whichever node runs
    the trial (only a Checkpoint's folder and this reach s3:// from a worker node), and outside the
    checkpoint folders, which Tune deletes (num_to_keep) while newer checkpoints still need their chunks.
    get_storage() is Ray's DeveloperAPI for exactly this."""
    st = tune.get_context().get_storage()
    return st.storage_filesystem, st.trial_fs_path


# --------------------------------------------------------------------------------------
# the trainable


def _tune_values(report: dict[str, Any], objective: str | None) -> dict[str, Any]:
    """What Tune writes to result.json / params.json: ±inf as "inf" strings, NaN as null (strict
    JSON), except a NaN objective, which pruners and Optuna must see as a number."""
    keep = {objective: report[objective]} if objective in report else {}
    return {**strict(report), **keep}


def train_trial(config: dict) -> None:
    """Tune function trainable: config → Learners (one per seed) → per-epoch report + checkpoint. An
    exception of the trial's own code is reported once (FATAL_ERROR: the driver's NoRetryOnDeterministicError
    takes its retries away), then raised; a transient one is raised for Tune to retry."""
    try:
        _train_trial(config)
    except CK.CheckpointError:
        raise  # reported where it was raised
    except Exception as e:
        if not transient(e):
            objective = config.get("objective")
            tune.report({FATAL_ERROR: f"{type(e).__name__}: {e}", DIVERGED: False,
                         **({objective: math.nan} if objective else {})})
        raise


def _train_trial(config: dict) -> None:
    # One "Checkpoint successfully created" line per trial and epoch would drown the progress table.
    logging.getLogger("ray.train._internal.storage").setLevel(logging.WARNING)
    ctx = tune.get_context()
    trial_id = ctx.get_trial_id()
    sweep = str(config.get("sweep", ""))
    objective = config.get("objective")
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
            try:
                rows, state = restore_state(Path(d), learners, seeds, trial_id, stored=ckpt.path)
            except CK.CheckpointError as e:
                # Every retry would restore the same file: say so in a result (the driver's
                # NoRetryOnDeterministicError callback then takes the trial's retries away), then fail.
                bad = {CHECKPOINT_ERROR: str(e), DIVERGED: False}
                if objective:
                    bad[objective] = math.nan
                tune.report(bad)
                raise
    write_curves(out / CURVES_FILE, rows)
    replay = CK.ReplayCheckpointer(*replay_storage(), restored=state)

    prov = [provenance_columns(c, sweep, trial_id) for c in cfgs]
    c0 = cfgs[0]
    cher_variant = c0.cher.variant if c0.method == "cher" else ""
    provenance = {
        "sweep": sweep, "trial_id": trial_id, "group_id": prov[0]["group_id"], "scale": c0.scale,
        "workers": c0.workers, "cher_variant": cher_variant, "env": c0.env, "method": c0.method,
        "seeds": seeds, "train_configs": {str(c.seed): c.to_dict() for c in cfgs}, "versions": versions(),
        "machine": machine(), "diverged": [],
        # The record that this attempt went on from a checkpoint rather than from scratch (data, unlike
        # Tune's own "Restored ... from checkpoint" log line, which a driver may exit before it receives).
        "restored": None if ckpt is None else {"epoch": learners[0].epoch,
                                               "checkpoint": ckpt.path.rstrip("/").rsplit("/", 1)[-1]},
    }
    _write_json(out / PROVENANCE_FILE, provenance)
    tags = {"sweep": sweep, "group_id": prov[0]["group_id"], M.ENV: c0.env, M.METHOD: c0.method,
            M.CHER_VARIANT: cher_variant, M.SCALE: c0.scale, M.WORKERS: c0.workers,
            "seeds": ",".join(map(str, seeds)), "n_seeds": len(seeds), "epochs_planned": c0.epochs}
    if len(seeds) == 1:
        tags[M.SEED] = seeds[0]

    # A checkpoint holds the replay buffers, so at paper scale a spec may thin them out; a failure
    # then retrains the epochs since the last one (their rows are dropped on restore).
    every = int(config.get("checkpoint_every", 1))
    while learners[0].epoch < c0.epochs:
        results = []
        for learner, s in zip(learners, seeds):
            try:
                results.append(train_epoch(learner, out / f"seed_{s}"))
            except TrainingError as e:
                epoch = learner.epoch  # run_epoch counts the epoch it starts
                provenance["diverged"].append({"seed": s, "epoch": epoch, "reason": str(e)})
                _write_json(out / PROVENANCE_FILE, provenance)
                last = {M.EPOCH: epoch, DIVERGED: True, DIVERGED_REASON: str(e), DIVERGED_SEED: s}
                if objective:
                    last[objective] = math.nan  # no score: Optuna records the suggestion as failed
                tune.report(_tune_values({**tags, **last}, objective))
                return
        rows += [{**p, **r} for p, r in zip(prov, results)]
        write_curves(out / CURVES_FILE, rows)
        epoch = learners[0].epoch
        report = _tune_values({**aggregate(results), **tags, DIVERGED: False}, objective)
        if epoch % every and epoch < c0.epochs:
            tune.report(report)
            continue
        with tempfile.TemporaryDirectory() as tmp:
            save_state(Path(tmp), learners, seeds, rows, replay)
            tune.report(report, checkpoint=tune.Checkpoint.from_directory(tmp))
