"""CLI contract of ``python -m cher_sweep.train --json``."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
import torch

from cher_sweep import metrics as M

# Constants of metrics.py that name provenance (recorded by the sweep layer, not per epoch by
# the learner) and the column list; every other string constant is a per-epoch metric.
NOT_EPOCH_METRICS = {M.SCALE, M.WORKERS, M.METHOD, M.ENV, M.SEED, M.CHER_VARIANT}
CHER_ONLY = {M.LAMBDA, M.PROX_SELECTED, M.PROX_ALL, M.FL_SELECTED, M.FL_RANDOM}


def epoch_metrics() -> set[str]:
    names = {v for k, v in vars(M).items() if k.isupper() and isinstance(v, str)}
    assert {M.TEST_SUCCESS, M.LAMBDA, M.SCALE} <= names
    return names - NOT_EPOCH_METRICS


def json_lines(method: str) -> list[dict]:
    out = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--method", method, "--scale", "smoke",
                          "--epochs", "2", "--cycles", "1", "--json"],
                         capture_output=True, text=True, check=True).stdout
    return [json.loads(line) for line in out.strip().splitlines()]


def test_json_lines_carry_every_metric_of_metrics_py():
    rows = json_lines("cher")
    assert [r[M.EPOCH] for r in rows] == [1, 2]
    want = epoch_metrics()
    for r in rows:
        missing = want - set(r)
        assert not missing, f"--json lacks {sorted(missing)}"
        for k in want:
            assert isinstance(r[k], (int, float)) and not isinstance(r[k], bool), k
        assert all(math.isfinite(r[k]) for k in want - CHER_ONLY), r
    assert rows[1][M.ENV_STEPS] == 2 * rows[0][M.ENV_STEPS] == 2 * 1 * 2 * 50
    assert set(M.PRINT_COLUMNS) <= set(rows[0])


def test_bad_set_is_one_line_without_traceback():
    p = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--set", "cher.lambda0=[1"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1] == "error: --set: cher.lambda0: got '[1'; the value must parse as YAML"


def test_a_dotted_key_under_a_value_says_how_to_set_the_value():
    """env is a string, not a section: ``--set env.name=X`` says to write ``env=X``."""
    p = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--set", "env.name=HandReach-v3"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    assert p.stderr.strip().splitlines()[-1] == \
        "error: env.name: got 'HandReach-v3'; env is a value, not a section; allowed: env=<value>"


def _refuse(name: str):
    raise ValueError(f"non-standard JSON constant {name}")


def test_json_is_strict_with_lambda_infinite():
    """λ = ∞ (proximity-only ranking) is written "inf", as in the sweep files; json.dumps would write
    Infinity, which strict readers (jq, JavaScript) refuse."""
    out = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--method", "cher", "--scale", "smoke",
                          "--epochs", "1", "--cycles", "1", "--set", "cher.lambda_schedule=fixed",
                          "--set", "cher.fixed_lambda=.inf", "--json"],
                         capture_output=True, text=True, check=True).stdout
    rows = [json.loads(line, parse_constant=_refuse) for line in out.strip().splitlines()]
    assert len(rows) == 1 and rows[0][M.LAMBDA] == "inf"


def test_a_device_this_machine_lacks_is_one_line_without_traceback():
    """--device cuda passes the config's check (cuda is a device) but this machine may have none: refused
    in one line before any env is built, exit 2, not a ConfigError traceback."""
    if torch.cuda.is_available():
        pytest.skip("this machine has a CUDA device")
    p = subprocess.run([sys.executable, "-m", "cher_sweep.train", "--device", "cuda", "--scale", "smoke", "--epochs", "1"],
                       capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr and p.stdout == ""
    assert p.stderr.strip() == "error: command line: device: got 'cuda'; allowed: cpu (no CUDA device is visible)"
