"""Metric names shared by the learner (which reports them) and analysis (which reads them).

One flat dict per epoch; keys are these constants. Tune writes them to progress.csv
and result.json verbatim, so analysis can rely on the same spelling.
"""

import json
import math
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


def to_json(obj: Any, **kw) -> str:
    return json.dumps(strict(obj), allow_nan=False, default=str, **kw)
