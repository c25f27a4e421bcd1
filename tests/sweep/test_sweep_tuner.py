"""The Tuner's parts, built without starting Ray: Optuna's random start sized to the samples, the
ConcurrencyLimiter, λ = ∞ in the param space, stop keys against Tune's own, the progress table."""

from __future__ import annotations

import math
import textwrap

from ray.tune.result import AUTO_RESULT_KEYS
from ray.tune.search import ConcurrencyLimiter
from ray.tune.search.optuna import OptunaSearch

from cher_sweep import metrics as M
from cher_sweep.sweep.spec import TUNE_RESULT_KEYS, load_spec
from cher_sweep.sweep.tuner import param_space, progress_reporter, search_components, startup_trials


def _spec(tmp_path, text):
    p = tmp_path / "s.yaml"
    p.write_text(textwrap.dedent(text))
    return load_spec(p)


SEARCH = """
name: s
scale: smoke
base: {method: cher}
seeds: [0, 1, 2]
search:
  num_samples: 12
  seeds_per_trial: 3
  space:
    cher.lambda0: {type: loguniform, low: 0.01, high: 10}
"""


def test_tpe_random_start_and_concurrency(tmp_path):
    spec = _spec(tmp_path, SEARCH)
    parts = search_components(spec, cpus=2)
    lim = parts["search_alg"]
    assert isinstance(lim, ConcurrencyLimiter) and lim.max_concurrent == 2
    assert isinstance(lim.searcher, OptunaSearch)
    assert lim.searcher._sampler._n_startup_trials == 3  # a quarter of 12, not Optuna's 10
    assert search_components(spec, max_concurrent=4, cpus=2)["search_alg"].max_concurrent == 4
    assert startup_trials(12, 2) == 3 and startup_trials(100, 2) == 10 and startup_trials(3, 4) == 3
    spec2 = _spec(tmp_path, SEARCH.replace("  seeds_per_trial: 3\n", "  seeds_per_trial: 3\n  max_concurrent: 1\n"))
    assert search_components(spec2, cpus=8)["search_alg"].max_concurrent == 1


def test_grid_has_no_objective_and_inf_is_text(tmp_path):
    spec = _spec(tmp_path, """
        name: g
        scale: smoke
        base: {method: cher, cher.lambda_schedule: fixed}
        grid: {cher.fixed_lambda: [1, .inf]}
    """)
    assert search_components(spec)["metric"] is None
    points = param_space(spec)["point"]["grid_search"]
    assert points == [{"cher.fixed_lambda": 1}, {"cher.fixed_lambda": "inf"}]
    assert spec.train_config({"cher.fixed_lambda": "inf"}, 0).cher.fixed_lambda == math.inf


def test_stop_keys_name_tunes_own():
    assert set(TUNE_RESULT_KEYS) <= set(AUTO_RESULT_KEYS)


def test_progress_columns_are_distinct(tmp_path):
    rep = progress_reporter(_spec(tmp_path, SEARCH))
    cols = rep._metric_columns
    titles = [cols[k] for k in (M.TEST_SUCCESS, f"seed_min/{M.TEST_SUCCESS}", f"seed_max/{M.TEST_SUCCESS}")]
    assert titles == [f"median {M.TEST_SUCCESS}", "seed min", "seed max"]
    assert len(set(cols.values())) == len(cols)
