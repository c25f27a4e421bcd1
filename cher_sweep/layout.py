"""The on-disk layout of a sweep, in one place: the file names the sweep layer writes and analysis
reads, and what makes a folder a sweep's.

A sweep lives in ``<storage>/<name>/``: our ``sweep.json`` (the spec and versions), Tune's experiment
files (``tuner.pkl``, ``experiment_state-*.json``, …) and one folder per trial, holding Tune's
``params.json`` / ``progress.csv`` / ``result.json`` and our ``curves.csv`` (one row per seed × epoch),
``provenance.json`` (per seed: the config, its group_id, diverged runs) and, for a trial that raised,
``error.txt``. A plan's looks (``analysis.decide``) are recorded in ``<data>/<plan>/looks.json``.
Stdlib only, no I/O: the sweep layer lists folders through pyarrow (any storage URI), analysis on disk.
"""

from __future__ import annotations

from typing import Callable, Iterable

SWEEP_FILE = "sweep.json"
CURVES_FILE = "curves.csv"
PROVENANCE_FILE = "provenance.json"
ERROR_FILE = "error.txt"
LOCK_FILE = ".driver.lock"  # cher_sweep.sweep.driver_lock: one driver per sweep folder
LOOKS_FILE = "looks.json"

# Tune's own files: a trial folder's, and the experiment's (by name or prefix)
PARAMS_FILE = "params.json"
PROGRESS_FILE = "progress.csv"
RESULT_FILE = "result.json"
TUNER_FILE = "tuner.pkl"
TUNE_STATE = (TUNER_FILE, "trainable.pkl", "experiment_state", "basic-variant-state", "search_gen_state",
              "searcher-state")

# What analysis reads of a sweep, by file name; checkpoint folders and replay chunks (the bulk) stay behind.
READ_FILES = (CURVES_FILE, PROVENANCE_FILE, PARAMS_FILE, PROGRESS_FILE, RESULT_FILE, SWEEP_FILE)
# What an export keeps of a trial folder.
TRIAL_FILES = (CURVES_FILE, PROVENANCE_FILE, ERROR_FILE)


def is_trial_folder(names: Iterable[str]) -> bool:
    """Whether a folder holding these file names is a trial's: Tune's params.json or progress.csv, or our
    curves.csv (an exported trial keeps only ours)."""
    return any(n in (PARAMS_FILE, PROGRESS_FILE, CURVES_FILE) for n in names)


def is_sweep_folder(names: Iterable[str], has_trial: Callable[[], bool], record_counts: bool = True) -> bool:
    """Whether a folder holding these file names is (part of) a sweep: Tune's experiment state, our
    sweep.json (unless ``record_counts`` is off: analysis needs runs, not a record of a start), or a
    trial folder inside it (``has_trial``, asked last: it lists the subfolders)."""
    names = list(names)
    if any(n.startswith(TUNE_STATE) for n in names) or (record_counts and SWEEP_FILE in names):
        return True
    return has_trial()
