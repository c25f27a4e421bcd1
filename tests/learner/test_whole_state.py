"""Whole state, every path.

Restore after epoch k, then continue: the metrics *and the whole learner state* equal an
uninterrupted run's, for every method, each env family and 2 workers. Two fresh processes with
the same seed report the same metrics.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.train import run_training
from conftest import TIMING, assert_same, untimed  # noqa: E402

METHODS = {
    "her": {"method": "her"},
    "cher_authors": {"method": "cher", "cher": {"variant": "authors"}},
    "cher_paper": {"method": "cher", "cher": {"variant": "paper"}},
    "herebp": {"method": "herebp"},
    "ddpg": {"method": "ddpg"},
}
ENVS = {"fetch": "FetchReach-v4", "hand_reach": "HandReach-v3", "hand_manipulate": "HandManipulateBlockRotateXYZ-v1"}


def untimed_state(s):
    s = dict(s)
    s["counters"] = {k: v for k, v in s["counters"].items() if k not in TIMING}
    return s


def config(method, env, epochs, **kw):
    d = {"env": env, "scale": "smoke", "epochs": epochs, "cycles": 1, "batches": 3, "test_rollouts": 1,
         "workers": 2, **METHODS[method], **kw}
    return TrainConfig.from_dict(d)


def check_restore(method, env, k=1, epochs=2, **kw):
    last = {}
    full = run_training(config(method, env, epochs, **kw),
                        report=lambda r, s: last.__setitem__("state", s()) if r[M.EPOCH] == epochs else None)
    saved = {}

    def keep(res, state):
        if res[M.EPOCH] == k:
            saved["state"] = pickle.dumps(state())  # what a checkpoint stores on disk

    run_training(config(method, env, k, **kw), report=keep)
    resumed = {}
    rest = run_training(config(method, env, epochs, **kw), restore=pickle.loads(saved["state"]),
                        report=lambda r, s: resumed.__setitem__("state", s()) if r[M.EPOCH] == epochs else None)
    assert [r[M.EPOCH] for r in rest] == list(range(k + 1, epochs + 1))
    assert untimed(rest) == untimed(full[k:])
    assert_same(untimed_state(resumed["state"]), untimed_state(last["state"]))
    return full


@pytest.mark.parametrize("method", sorted(METHODS))
def test_restore_then_continue_equals_uninterrupted_fetch(method):
    full = check_restore(method, ENVS["fetch"])
    if method.startswith("cher"):
        assert not np.isnan(full[-1][M.FL_RANDOM])  # the selector's private stream is in the comparison


@pytest.mark.parametrize("method, family", [("cher_authors", "hand_reach"), ("herebp", "hand_manipulate")])
def test_restore_then_continue_equals_uninterrupted_hands(method, family):
    check_restore(method, ENVS[family])


@pytest.mark.slow
@pytest.mark.parametrize("family", ["hand_reach", "hand_manipulate"])
@pytest.mark.parametrize("method", sorted(METHODS))
def test_restore_after_epoch_2_of_3_every_method_and_hand_family(method, family):
    check_restore(method, ENVS[family], k=2, epochs=3, cycles=2)


# --------------------------------------------------------------------------------------
# 3b: fresh processes


def cli_metrics(env, method, hash_seed, extra=()):
    cmd = [sys.executable, "-m", "cher_sweep.train", "--env", env, "--method", method, "--scale", "smoke",
           "--epochs", "2", "--cycles", "1", "--workers", "2", "--seed", "5", "--json", *extra]
    # Different hash seeds: nothing may hang on Python's per-process string hashing.
    return subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONHASHSEED": str(hash_seed)})


def finish(p):
    out, err = p.communicate(timeout=600)
    assert p.returncode == 0, err
    return [json.loads(line) for line in out.strip().splitlines()]


def check_fresh_processes(env, method):
    a, b = cli_metrics(env, method, 1), cli_metrics(env, method, 2)
    ra, rb = finish(a), finish(b)
    assert [r[M.EPOCH] for r in ra] == [1, 2]
    assert untimed(ra) == untimed(rb)
    # the comparison covers the learning metrics, not only counters
    assert {M.TEST_SUCCESS, M.LOSS_Q, M.LOSS_PI, M.Q_MEAN, M.STATS_O_MEAN} <= set(untimed(ra)[0])
    return ra


def test_two_fresh_processes_same_seed_same_metrics():
    check_fresh_processes("FetchReach-v4", "cher")


@pytest.mark.slow
@pytest.mark.parametrize("env, method", [("HandManipulatePenRotate-v1", "herebp"), ("HandReach-v3", "her")])
def test_two_fresh_processes_same_seed_same_metrics_hands(env, method):
    ra = check_fresh_processes(env, method)
    assert untimed(finish(cli_metrics(env, method, 1, ["--seed", "6"]))) != untimed(ra)
