"""Metric names shared by the learner (which reports them) and analysis (which reads them).

One flat dict per epoch; keys are these constants. Tune writes them to progress.csv
and result.json verbatim, so analysis can rely on the same spelling.
"""

import json
import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping


EPOCH = "epoch"
TEST_SUCCESS = "test/success_rate"  # the paper's metric: final-step success of the test episodes
# Running AUC: the mean of test/success_rate over the epochs so far (1.0 = success 1.0 from epoch 1).
# Rewards learning faster where final scores saturate (FetchReach), e.g. as an Optuna objective.
TEST_SUCCESS_AUC = "test/success_auc"
TEST_MEAN_Q = "test/mean_Q"
# Share of the test episodes whose goal is already met at reset: the score of a policy that holds still
# (HandReach: about 0.1, its goal is the initial pose with probability 0.1). Policy-independent.
TEST_MET_AT_RESET = "test/met_at_reset"
TRAIN_SUCCESS = "train/success_rate"
ENV_STEPS = "env_steps"  # training env steps so far (test steps excluded)
TEST_ENV_STEPS = "test_env_steps"
GRAD_STEPS = "grad_steps"
EPISODES = "episodes"
TIME_S = "time_s"  # wall seconds of training so far, summed over epochs (restores included)
# CPU seconds of the trial's process training so far (restores included): the core time a run costs,
# which wall time overstates on a loaded machine. Absent where the run was restored from a checkpoint
# that predates it.
CPU_TIME_S = "cpu_time_s"
EPOCH_TIME_S = "epoch_time_s"
STEPS_PER_S = "env_steps_per_s"  # this epoch's training env steps / its wall time
LOSS_Q = "train/loss_q"
LOSS_PI = "train/loss_pi"
Q_MEAN = "train/q_mean"
Q_MIN = "train/q_min"
Q_MAX = "train/q_max"
STATS_O_MEAN = "stats_o/mean"
STATS_O_STD = "stats_o/std"
STATS_G_MEAN = "stats_g/mean"
STATS_G_STD = "stats_g/std"
SELECT_TIME_S = "select/time_s"  # wall seconds spent in the selector this epoch
# Rollout batches (training and test) discarded this epoch because MuJoCo flagged a bad state
# or an observation was not finite; each was regenerated, as baselines did (A6).
REGENERATED = "rollout/regenerated"

# Selection statistics (CHER): reported by the selector, per epoch.
LAMBDA = "select/lambda"
PROX_SELECTED = "select/proximity_selected"
PROX_ALL = "select/proximity_all"
FL_SELECTED = "select/fl_selected"
FL_RANDOM = "select/fl_random"

# Provenance recorded with every result (also in params.json).
SCALE = "scale"
WORKERS = "workers"
METHOD = "method"
ENV = "env"
SEED = "seed"
CHER_VARIANT = "cher_variant"

# The clocks: they differ between any two runs of one seed, so equality checks leave them out.
CLOCKS = frozenset({TIME_S, CPU_TIME_S, EPOCH_TIME_S, STEPS_PER_S, SELECT_TIME_S})

PRINT_COLUMNS = (EPOCH, TEST_SUCCESS, TRAIN_SUCCESS, ENV_STEPS, GRAD_STEPS, TIME_S, STEPS_PER_S)

# The provenance columns that open every curves.csv row, in this order: the contract between
# cher_sweep.sweep.trainable (which writes them) and analysis.load (which reads them).
PROVENANCE_COLUMNS = ("sweep", "trial_id", "group_id", "env", "method", "cher_variant", "lambda0", "eta",
                      "fixed_lambda", "lambda_schedule", "seed", "scale", "workers", "epochs_planned")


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


def csv_cell(v: Any) -> Any:
    """A curves.csv cell: None empty, ±inf as the sweep files spell it (``strict``); NaN stays "nan"."""
    if v is None:
        return ""
    return strict(v) if isinstance(v, float) and math.isinf(v) else v


def to_json(obj: Any, **kw) -> str:
    return json.dumps(strict(obj), allow_nan=False, default=str, **kw)


def core_hours(core_seconds: float) -> float:
    """Core-seconds (a trial's CPU time, or its wall time × its CPUs) in core-hours: the one unit every
    cost is quoted in, by the sweep's --dry-run, decide's estimates and the reports' tables."""
    return float(core_seconds) / 3600


# --------------------------------------------------------------------------------------
# what each column may hold: analysis refuses a value outside it (impossible data is never ranked)


@dataclass(frozen=True)
class Bound:
    """What a curves.csv column may hold. An empty cell is "not measured" unless ``required``."""

    low: float = -math.inf
    high: float = math.inf
    integer: bool = False
    inf_ok: bool = False  # +inf is a value (λ = ∞: proximity-only ranking), not an overflow
    required: bool = False  # every row of a run has it: the learner reports it every epoch

    def allowed(self) -> str:
        kind = "an integer" if self.integer else "a number"
        if self.low == 0.0 and self.high == 1.0:
            return "a rate in [0, 1]"
        rng = f" ≥ {self.low:g}" if self.high == math.inf else f" in [{self.low:g}, {self.high:g}]"
        return kind + ("" if self.low == -math.inf and self.high == math.inf else rng) + (
            ", or inf" if self.inf_ok else "")


_RATE = Bound(0.0, 1.0)
_COUNT = Bound(0.0)
# The columns with bounds (above): rates lie in [0, 1], counts and times are ≥ 0, and the
# learner raises on a non-finite value (the run diverges: no row), so ±inf and NaN where required
# are impossible. Every other numeric column must be finite when present.
BOUNDS: Mapping[str, Bound] = MappingProxyType({
    EPOCH: Bound(1.0, integer=True, required=True),
    SEED: Bound(0.0, integer=True, required=True),
    "workers": Bound(1.0, integer=True, required=True),
    "epochs_planned": Bound(1.0, integer=True, required=True),
    "lambda0": Bound(0.0), "eta": Bound(0.0), "fixed_lambda": Bound(0.0, inf_ok=True),
    TEST_SUCCESS: Bound(0.0, 1.0, required=True), TEST_SUCCESS_AUC: _RATE, TEST_MET_AT_RESET: _RATE,
    TRAIN_SUCCESS: _RATE,
    ENV_STEPS: _COUNT, TEST_ENV_STEPS: _COUNT, GRAD_STEPS: _COUNT, EPISODES: _COUNT, TIME_S: _COUNT,
    CPU_TIME_S: _COUNT,
    EPOCH_TIME_S: _COUNT, STEPS_PER_S: _COUNT, SELECT_TIME_S: _COUNT, REGENERATED: _COUNT,
    LOSS_Q: _COUNT, STATS_O_STD: _COUNT, STATS_G_STD: _COUNT,
    LAMBDA: Bound(0.0, inf_ok=True),
})
