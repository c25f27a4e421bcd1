"""Sweeps on a local 2-CPU Ray: the smoke spec end to end, a failing trial retried from its
checkpoint, and Optuna seed groups with ASHA. Marked `ray` (run by CI, not by `make test`)."""

from __future__ import annotations

import csv
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from cher_sweep import metrics as M
from cher_sweep import run
from cher_sweep.spec import load_spec
from cher_sweep.tuner import build_tuner, search_components
from cher_sweep.trainable import METRIC_COLUMNS, PROVENANCE_COLUMNS

pytestmark = [pytest.mark.ray, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[1]
# Smaller than the smoke preset: seconds per trial.
TINY = ["epochs=2", "cycles=1", "batches=2", "test_rollouts=1"]


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def trial_dirs(exp: Path) -> list[Path]:
    return sorted(p for p in exp.iterdir() if p.is_dir() and (p / "params.json").exists())


def test_smoke_spec_end_to_end(ray_start_2_cpus, tmp_path, capsys):
    storage = tmp_path / "results"
    rc = run.main([str(ROOT / "search_spaces/smoke.yaml"), "--scale", "smoke", "--storage", str(storage),
                   "--verbose", "0", *[a for kv in TINY[1:] for a in ("--set", kv)]])
    out = capsys.readouterr().out
    assert rc == 0, out
    exp = storage / "smoke"
    assert f"results: {exp}" in out
    assert "final median" in out or "median test/success_rate" in out  # analysis' table, or the built-in one

    sweep = json.loads((exp / "sweep.json").read_text())
    assert {"name", "description", "scale", "spec_file", "spec", "versions"} <= set(sweep)
    assert sweep["name"] == "smoke" and sweep["scale"] == "smoke" and sweep["spec"]["name"] == "smoke"
    assert {"python", "torch", "ray", "gymnasium_robotics", "mujoco", "numpy", "cher_sweep"} <= set(sweep["versions"])

    spec = load_spec(ROOT / "search_spaces/smoke.yaml")
    dirs = trial_dirs(exp)
    assert len(dirs) == len(spec.trials())
    methods = set()
    for d in dirs:
        prov = json.loads((d / "provenance.json").read_text())
        assert {"sweep", "trial_id", "group_id", "scale", "workers", "cher_variant", "seeds", "train_configs",
                "versions"} <= set(prov)
        assert prov["scale"] == "smoke" and prov["seeds"] == [0]
        cfg = prov["train_configs"]["0"]
        assert (cfg["cycles"], cfg["batches"]) == (1, 2)

        curve = rows(d / "curves.csv")
        header = list(curve[0])
        assert header[: len(PROVENANCE_COLUMNS)] == list(PROVENANCE_COLUMNS)
        assert set(METRIC_COLUMNS) <= set(header)
        assert [int(r["epoch"]) for r in curve] == [1, 2]
        assert {r["group_id"] for r in curve} == {prov["group_id"]}
        method = curve[0]["method"]
        methods.add((method, curve[0]["cher_variant"]))
        if method == "cher":
            assert curve[0]["lambda0"] == "1.0" and curve[0]["lambda_schedule"] and curve[0]["fixed_lambda"] == ""
            assert curve[0]["select/lambda"] != ""
            snap = np.load(d / "seed_0/selection_snapshots/epoch_002.npz")
            assert {"epoch", "candidates", "selected", "desired"} <= set(snap.files)
            assert snap["selected"].dtype == bool and snap["candidates"].shape[0] == snap["selected"].shape[0]
        else:
            assert curve[0]["lambda0"] == curve[0]["cher_variant"] == curve[0]["eta"] == ""

        progress = rows(d / "progress.csv")
        assert [int(r["epoch"]) for r in progress] == [1, 2]
        for k in (M.TEST_SUCCESS, M.TRAIN_SUCCESS, M.ENV_STEPS, M.GRAD_STEPS, M.TIME_S, "group_id", "scale",
                  "workers", "cher_variant"):
            assert k in progress[0], k
        assert len(list(d.glob("checkpoint_*"))) <= 2  # keep the last few
    assert methods == {("ddpg", ""), ("her", ""), ("herebp", ""), ("cher", "authors"), ("cher", "paper")}


@pytest.mark.parametrize("every, fail_at, epochs", [(1, 2, 4), (2, 4, 5)])
def test_failing_trial_resumes_from_checkpoint(ray_start_2_cpus, tmp_path, every, fail_at, epochs):
    """With checkpoint_every = 2 the failure at epoch 4 restores epoch 2's checkpoint, after epoch 3
    was already reported: epoch 3 is trained again and must appear once."""
    spec_file = tmp_path / "fail.yaml"
    spec_file.write_text(textwrap.dedent(f"""
        name: fail
        scale: smoke
        base: {{env: FetchReach-v4, method: her, epochs: {epochs}, cycles: 1, batches: 2, test_rollouts: 1}}
        max_failures: 2
        checkpoint_every: {every}
    """))
    spec = load_spec(spec_file)
    results = build_tuner(spec, str(tmp_path / "results"), extra_config={"_fail_at_epoch": fail_at}, verbose=0).fit()
    assert len(results) == 1 and results[0].error is None
    (d,) = trial_dirs(tmp_path / "results/fail")
    assert (d / ".failed_once").exists(), "the failure was injected"
    expected = list(range(1, epochs + 1))
    assert [int(r["epoch"]) for r in rows(d / "progress.csv")] == expected
    curve = rows(d / "curves.csv")
    assert [int(r["epoch"]) for r in curve] == expected
    steps = [int(r["env_steps"]) for r in curve]
    assert steps == [steps[0] * e for e in expected], "counters continue from the checkpoint"


def test_optuna_seed_groups_with_asha(ray_start_2_cpus, tmp_path):
    spec_file = tmp_path / "opt.yaml"
    spec_file.write_text(textwrap.dedent("""
        name: opt
        scale: smoke
        base: {env: FetchReach-v4, method: her, epochs: 3, cycles: 1, batches: 2, test_rollouts: 1}
        seeds: [0, 1]
        search:
          num_samples: 3
          seeds_per_trial: 2
          pruner: asha
          grace_period: 1
          space:
            noise_eps: {type: uniform, low: 0.1, high: 0.3}
            random_eps: {type: choice, values: [0.2, 0.3]}
    """))
    spec = load_spec(spec_file)
    from ray.tune.schedulers import ASHAScheduler
    from ray.tune.search.optuna import OptunaSearch
    parts = search_components(spec)
    assert isinstance(parts["scheduler"], ASHAScheduler) and isinstance(parts["search_alg"], OptunaSearch)
    assert parts["metric"] == M.TEST_SUCCESS and parts["num_samples"] == 3
    results = build_tuner(spec, str(tmp_path / "results"), verbose=0).fit()
    assert len(results) == 3 and all(r.error is None for r in results)
    suggested = set()
    for d in trial_dirs(tmp_path / "results/opt"):
        prov = json.loads((d / "provenance.json").read_text())
        assert prov["seeds"] == [0, 1] and set(prov["train_configs"]) == {"0", "1"}
        noise = {c["noise_eps"] for c in prov["train_configs"].values()}
        assert len(noise) == 1, "both seeds train the same suggestion"
        suggested.add(noise.pop())
        curve = rows(d / "curves.csv")
        progress = rows(d / "progress.csv")
        assert len(curve) == 2 * len(progress) and progress
        for p in progress:
            e = p["epoch"]
            per_seed = [float(r[M.TEST_MEAN_Q]) for r in curve if r["epoch"] == e]
            assert sorted(int(r["seed"]) for r in curve if r["epoch"] == e) == [0, 1]
            assert float(p[M.TEST_MEAN_Q]) == pytest.approx(float(np.median(per_seed)))
            assert float(p[f"seed_min/{M.TEST_MEAN_Q}"]) == pytest.approx(min(per_seed))
            assert p["n_seeds"] == "2"
    assert len(suggested) == 3


class _FakeTrial:
    """What the loggers touch of a Tune Trial (no Ray needed)."""

    checkpoint = None
    config: dict = {}

    def __init__(self, path: Path):
        self.local_path = str(path)

    def init_local_path(self):
        Path(self.local_path).mkdir(parents=True, exist_ok=True)


def test_loggers_drop_rows_past_the_restored_epoch(tmp_path):
    from cher_sweep.trainable import ResumableCSVLogger, ResumableJsonLogger

    trial = _FakeTrial(tmp_path)
    first = ResumableCSVLogger(), ResumableJsonLogger()
    for e in range(1, 6):  # a driver that logged epochs 1..5, then died
        for cb in first:
            cb.log_trial_result(e, trial, {"epoch": e, "training_iteration": e, "x": e * 10})
    # The resumed driver restores from the checkpoint of epoch 2; its first result is epoch 3.
    second = ResumableCSVLogger(), ResumableJsonLogger()
    for e in (3, 4):
        for cb in second:
            cb.log_trial_result(e, trial, {"training_iteration": e, "epoch": e, "x": e * 10, "new_key": 1})
    assert [int(r["epoch"]) for r in rows(tmp_path / "progress.csv")] == [1, 2, 3, 4]
    assert [r["x"] for r in rows(tmp_path / "progress.csv")] == ["10", "20", "30", "40"]  # header kept aligned
    lines = [json.loads(x) for x in (tmp_path / "result.json").read_text().splitlines()]
    assert [r["epoch"] for r in lines] == [1, 2, 3, 4]
