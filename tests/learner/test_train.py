import json
import math
import pickle
import subprocess
import sys

import pytest

from cher_sweep import metrics as M
from cher_sweep.config import TrainConfig
from cher_sweep.learner.train import TrainingError, run_training
from conftest import untimed



def tiny(**kw):
    d = {"env": "FetchReach-v4", "scale": "smoke", "epochs": 3, "cycles": 2, "batches": 3, "test_rollouts": 1}
    d.update(kw)
    return TrainConfig.from_dict(d)


def test_same_seed_same_curve_different_seed_different():
    a = untimed(run_training(tiny(seed=3)))
    b = untimed(run_training(tiny(seed=3)))
    c = untimed(run_training(tiny(seed=4)))
    assert a == b
    assert a != c
    assert [h[M.EPOCH] for h in a] == [1, 2, 3]
    assert a[-1][M.ENV_STEPS] == 3 * 2 * 2 * 50 and a[-1][M.GRAD_STEPS] == 3 * 2 * 3


@pytest.mark.parametrize("env, workers", [("FetchReach-v4", 1), ("HandManipulatePenRotate-v1", 2)])
def test_restore_after_epoch_2_continues_bit_for_bit(env, workers):
    full = run_training(tiny(env=env, workers=workers))
    saved = {}

    def keep(res, state):
        if res[M.EPOCH] == 2:
            saved["state"] = pickle.dumps(state())  # what a checkpoint stores on disk

    run_training(tiny(env=env, workers=workers, epochs=2), report=keep)
    rest = run_training(tiny(env=env, workers=workers), restore=pickle.loads(saved["state"]))
    assert len(rest) == 1
    assert untimed(rest) == untimed(full[2:])


def test_restore_refuses_a_different_config():
    saved = {}
    run_training(tiny(epochs=1), report=lambda r, s: saved.setdefault("s", s()))
    with pytest.raises(TrainingError, match="different config.*seed"):
        run_training(tiny(seed=9), restore=saved["s"])


def test_workers_batch_and_counters():
    h = run_training(tiny(workers=3, epochs=1))[-1]
    assert h[M.ENV_STEPS] == 2 * 3 * 2 * 50
    assert h[M.TEST_ENV_STEPS] == 1 * 3 * 2 * 50
    assert 0.0 <= h[M.TEST_SUCCESS] <= 1.0


def test_cpu_time_is_reported_and_a_restore_without_it_leaves_it_out():
    """cpu_time_s is this process's CPU time of training, summed over epochs; a run restored from a
    checkpoint that predates it cannot know its total, so it reports none (analysis then falls back to
    time_s) rather than a count that starts at the restore."""
    from cher_sweep.learner.train import Learner, train_epoch

    learner = Learner(tiny(epochs=3))
    cpu = [train_epoch(learner)[M.CPU_TIME_S] for _ in range(2)]
    assert all(math.isfinite(c) and c > 0 for c in cpu) and cpu[1] > cpu[0]
    old = learner.state_dict()
    del old["counters"][M.CPU_TIME_S]
    again = Learner(tiny(epochs=3))
    again.load_state_dict(old)
    h = train_epoch(again)
    assert h[M.EPOCH] == 3 and M.CPU_TIME_S not in h and h[M.TIME_S] > 0


def test_nan_stops_the_run_naming_epoch_and_quantity():
    # NaN weights give NaN actions: every rollout batch is then unstable, regenerated until the cap, and stops the run.
    with pytest.raises(TrainingError, match=r"epoch 1: non-finite (critic loss|actor loss|observation|simulation state)"):
        run_training(tiny(ddpg={"q_lr": 1e30, "pi_lr": 1e30}))


def test_cli_json_lines():
    out = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--scale", "smoke", "--epochs", "2", "--json"],
                         capture_output=True, text=True, check=True).stdout.strip().splitlines()
    rows = [json.loads(line) for line in out]
    assert [r[M.EPOCH] for r in rows] == [1, 2]
    for k in (M.EPOCH, M.TEST_SUCCESS, M.ENV_STEPS, M.GRAD_STEPS, M.TIME_S):
        assert k in rows[0]


def test_cli_plain_lines_and_bad_input():
    p = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--scale", "smoke", "--epochs", "1", "--method", "ddpg"],
                       capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.startswith("epoch   1  test ")
    p = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--env", "FetchRech-v4"], capture_output=True, text=True)
    assert p.returncode == 2
    assert "env: got 'FetchRech-v4'" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_her_learns_fetchreach():
    """Acceptance 1 in small: HER, 1 worker, 10 cycles, reaches 0.9 test success by epoch 5 (seed 0)."""
    h = run_training(TrainConfig.from_dict({"env": "FetchReach-v4", "method": "her", "epochs": 5, "cycles": 10,
                                            "workers": 1, "seed": 0}))
    assert max(r[M.TEST_SUCCESS] for r in h) >= 0.9
