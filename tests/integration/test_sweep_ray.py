"""Sweeps on a local 2-CPU Ray: the smoke spec end to end, a failing trial retried from its
checkpoint, a diverging trial stopped once, the CLI's exit status after a trial error, Optuna seed
groups with ASHA, and MLflow tracking. Marked `ray` (run by CI, not by `make test`).

Failures are injected by wrapping the trainable (train_trial with train_epoch wrapped), never
through a hook in the production code."""

from __future__ import annotations

import csv
import json
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from ray import cloudpickle

from cher_sweep import metrics as M
from cher_sweep.sweep import run
from cher_sweep.sweep import trainable as T
from cher_sweep.learner.train import machine
from conftest import wait_for
from cher_sweep.sweep.spec import load_spec
from cher_sweep.sweep.trainable import METRIC_COLUMNS, PROVENANCE_COLUMNS
from cher_sweep.sweep.tuner import build_tuner, restore_tuner, search_components, tracker_callback

# The wrapped trainables below travel to Ray's workers by value (this module is not importable there).
cloudpickle.register_pickle_by_value(sys.modules[__name__])

pytestmark = [pytest.mark.ray, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[2]
# Smaller than the smoke preset: seconds per trial.
TINY = ["epochs=2", "cycles=1", "batches=2", "test_rollouts=1"]


def rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def trial_dirs(exp: Path) -> list[Path]:
    return sorted(p for p in exp.iterdir() if p.is_dir() and (p / "params.json").exists())


def last_per_epoch(path: Path) -> list[dict[str, str]]:
    """progress.csv read as the README says: Tune's log may repeat epochs after a retry; the last row wins."""
    by: dict[int, dict[str, str]] = {}
    for r in rows(path):
        if r.get("epoch"):
            by[int(r["epoch"])] = r
    return [by[e] for e in sorted(by)]


def _with_epoch_hook(config: dict, after_epoch) -> None:
    """train_trial with every train_epoch followed by after_epoch(learner, config)."""
    from cher_sweep.sweep import trainable

    original = trainable.train_epoch

    def epoch(learner, artifact_dir=None):
        res = original(learner, artifact_dir)
        after_epoch(learner, config)
        return res

    trainable.train_epoch = epoch
    try:
        trainable.train_trial(config)
    finally:
        trainable.train_epoch = original


def _fail_once(learner, config) -> None:
    marker = Path(".failed_once")  # in the trial's working directory, synced with its artifacts
    if learner.epoch == config["_fail_at"] and not marker.exists():
        marker.touch()
        raise OSError(f"injected transient failure at epoch {learner.epoch}")  # a fault a retry can pass


def failing_once_trial(config: dict) -> None:
    _with_epoch_hook(config, _fail_once)


def _diverge(learner, config) -> None:
    from cher_sweep.learner.train import TrainingError

    if learner.epoch == config["_diverge_at"] and learner.cfg.seed == config["_diverge_seed"]:
        with open(config["_attempts"], "a") as f:
            f.write(f"{learner.epoch}\n")
        raise TrainingError(f"epoch {learner.epoch}: non-finite critic loss (injected, seed {learner.cfg.seed})")


def diverging_trial(config: dict) -> None:
    _with_epoch_hook(config, _diverge)


def always_failing_trial(config: dict) -> None:
    raise RuntimeError("boom: a trial that cannot start")


class _Payload:
    """Unpickled, it creates a file (what a crafted state.pt in a shared storage folder could do)."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _poison_then_fail(learner, config) -> None:
    """After epoch 1's checkpoint: replace its state.pt with a payload, then fail, so the retry restores it."""
    import torch

    if learner.epoch == 2:
        for f in Path(config["_exp"]).glob("*/checkpoint_*/state.pt"):
            torch.save({"format": 2, "seeds": [0], "learners": [{"x": _Payload(config["_marker"])}]}, f)
        raise OSError("injected transient failure after poisoning the checkpoint")


def poisoning_trial(config: dict) -> None:
    with open(config["_attempts"], "a") as f:
        f.write("start\n")
    _with_epoch_hook(config, _poison_then_fail)


def test_smoke_spec_end_to_end(ray_start_2_cpus, tmp_path, capsys):
    storage = tmp_path / "results"
    rc = run.main([str(ROOT / "search_spaces/smoke.yaml"), "--scale", "smoke", "--storage", str(storage),
                   *[a for kv in TINY[1:] for a in ("--set", kv)]])
    captured = capsys.readouterr()
    out, err = captured.out, captured.err
    assert rc == 0, out
    exp = storage / "smoke"
    assert f"results: {exp}" in out
    # by default: where the results go, first; then one progress line per report, no Tune status block
    n = len(load_spec(ROOT / "search_spaces/smoke.yaml").trials())
    assert err.index(f"results: {exp}") < err.index("trials "), err
    assert f"trials {n}/{n} done, 0 running · epochs {2 * n}/{2 * n}" in err, err
    assert "Result logdir" not in out + err and "== Status ==" not in out + err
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
                "versions", "machine"} <= set(prov)
        assert prov["scale"] == "smoke" and prov["seeds"] == [0]
        assert prov["machine"] == machine()  # the CPU kind its floats were computed on (cher_sweep.reproduce)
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

    # The committable copy (reports/data): no checkpoints or Tune state, and the same tables as the original.
    from analysis import __main__ as analysis_cli
    from analysis.export import main as export
    assert export([str(exp), "--to", str(tmp_path / "data"), "--snapshots"]) == 0
    copy = tmp_path / "data" / "smoke"
    assert not list(copy.rglob("checkpoint_*")) and not list(copy.glob("experiment_state-*"))
    assert list(copy.rglob("selection_snapshots/epoch_002.npz"))
    for src, out in ((exp, "from_sweep"), (copy, "from_copy")):
        assert analysis_cli.main([str(src), "--out", str(tmp_path / out), "--tables-only", "--quiet"]) == 0
    made = sorted(p.relative_to(tmp_path / "from_sweep") for p in (tmp_path / "from_sweep").rglob("*") if p.is_file())
    assert made and made == sorted(p.relative_to(tmp_path / "from_copy")
                                   for p in (tmp_path / "from_copy").rglob("*") if p.is_file())
    for rel in made:
        assert (tmp_path / "from_sweep" / rel).read_bytes() == (tmp_path / "from_copy" / rel).read_bytes(), rel


@pytest.mark.parametrize("every, fail_at, epochs", [(1, 2, 4), (2, 4, 5)])
def test_failing_trial_resumes_from_checkpoint(ray_start_2_cpus, tmp_path, every, fail_at, epochs):
    """With checkpoint_every = 2 the failure at epoch 4 restores epoch 2's checkpoint, after epoch 3
    was already reported: epoch 3 is trained again and must appear once in curves.csv."""
    spec_file = tmp_path / "fail.yaml"
    spec_file.write_text(textwrap.dedent(f"""
        name: fail
        scale: smoke
        base: {{env: FetchReach-v4, method: her, epochs: {epochs}, cycles: 1, batches: 2, test_rollouts: 1}}
        max_failures: 2
        checkpoint_every: {every}
    """))
    spec = load_spec(spec_file)
    results = build_tuner(spec, str(tmp_path / "results"), extra_config={"_fail_at": fail_at}, verbose=0,
                          trainable=failing_once_trial).fit()
    assert len(results) == 1 and results[0].error is None
    (d,) = trial_dirs(tmp_path / "results/fail")
    assert (d / ".failed_once").exists(), "the failure was injected"
    expected = list(range(1, epochs + 1))
    curve = rows(d / "curves.csv")
    assert [int(r["epoch"]) for r in curve] == expected
    steps = [int(r["env_steps"]) for r in curve]
    assert steps == [steps[0] * e for e in expected], "counters continue from the checkpoint"
    # Tune's own log, read with the last row per epoch winning, agrees with curves.csv.
    progress = last_per_epoch(d / "progress.csv")
    assert [int(r["epoch"]) for r in progress] == expected
    assert [r[M.TEST_MEAN_Q] for r in progress] == [r[M.TEST_MEAN_Q] for r in curve]


def test_diverged_trial_stops_once_even_on_resume(ray_start_2_cpus, tmp_path):
    spec_file = tmp_path / "div.yaml"
    spec_file.write_text(textwrap.dedent("""
        name: div
        scale: smoke
        base: {env: FetchReach-v4, method: her, epochs: 4, cycles: 1, batches: 2, test_rollouts: 1}
        seeds: [0, 1]
        max_failures: 3
    """))
    spec = load_spec(spec_file)
    attempts = tmp_path / "attempts.txt"
    storage = str(tmp_path / "results")
    extra = {"_diverge_at": 2, "_diverge_seed": 1, "_attempts": str(attempts)}
    results = build_tuner(spec, storage, extra_config=extra, verbose=0, trainable=diverging_trial).fit()
    assert all(r.error is None for r in results)
    by_seed = {r.metrics["seed"]: r.metrics for r in results}
    assert by_seed[0]["diverged"] is False and by_seed[0]["epoch"] == 4
    m = by_seed[1]
    assert m["diverged"] is True and m["epoch"] == 2 and m["diverged_seed"] == 1
    assert "non-finite critic loss" in m["diverged_reason"]
    assert attempts.read_text().split() == ["2"], "no retry of a diverged trial"
    d1 = next(d for d in trial_dirs(tmp_path / "results/div") if "_s1_" in d.name)
    # The trial's artifacts reach storage with its last sync, which a loaded machine may finish after fit
    # returns: wait for the data that records the divergence, then check all of it.
    def diverged_recorded():
        try:
            prov = json.loads((d1 / "provenance.json").read_text())
        except (OSError, ValueError):  # not there yet, or mid-write
            return None
        return prov if prov["diverged"] else None

    prov = wait_for(diverged_recorded, "provenance.json to record the divergence")
    assert [(x["seed"], x["epoch"]) for x in prov["diverged"]] == [(1, 2)]
    assert [int(r["epoch"]) for r in rows(d1 / "curves.csv")] == [1]
    from analysis.load import load_sweeps
    warnings = load_sweeps([tmp_path / "results/div"]).warnings
    assert any("1 runs diverged" in w and "seed 1 at epoch 2" in w for w in warnings), warnings
    # --resume: the diverged trial is finished, so it is not trained again.
    again = restore_tuner(spec, storage, trainable=diverging_trial).fit()
    assert attempts.read_text().split() == ["2"]
    assert sorted(r.metrics["diverged"] for r in again) == [False, True]


def test_a_crafted_checkpoint_runs_nothing_and_fails_its_trial_unretried(ray_start_2_cpus, tmp_path):
    spec_file = tmp_path / "bad.yaml"
    spec_file.write_text(textwrap.dedent("""
        name: bad
        scale: smoke
        base: {env: FetchReach-v4, method: her, epochs: 3, cycles: 1, batches: 2, test_rollouts: 1}
        max_failures: 3
    """))
    spec = load_spec(spec_file)
    attempts, marker = tmp_path / "attempts.txt", tmp_path / "payload_ran"
    extra = {"_exp": str(tmp_path / "results/bad"), "_marker": str(marker), "_attempts": str(attempts)}
    (r,) = build_tuner(spec, str(tmp_path / "results"), extra_config=extra, verbose=0,
                       trainable=poisoning_trial).fit()
    assert not marker.exists(), "restoring the checkpoint ran its payload"
    # The first attempt and one retry, which met the crafted file: not the 3 retries max_failures allows.
    assert attempts.read_text().split() == ["start", "start"]
    assert r.error is not None
    last = str(r.error).strip().splitlines()[-1]
    (d,) = trial_dirs(tmp_path / "results/bad")
    (ckpt,) = d.glob("checkpoint_*")
    assert f"{ckpt}/state.pt: not a valid checkpoint: it names io.open" in last, last
    assert r.metrics.get(T.CHECKPOINT_ERROR, "").startswith(f"{ckpt}/state.pt: "), r.metrics


def _raise_in_epoch_2(learner, config) -> None:
    with open(config["_attempts"], "a") as f:
        f.write("epoch 2\n" if learner.epoch == 2 else "")
    if learner.epoch == 2:
        raise ValueError("a bug of the trial's own code")


def bug_trial(config: dict) -> None:
    _with_epoch_hook(config, _raise_in_epoch_2)


def test_a_deterministic_error_is_reported_once_not_retried(ray_start_2_cpus, tmp_path):
    """The trial's own code raised: each retry from its checkpoint would raise the same, so there is none;
    an OSError (a transient fault) is retried (test_failing_trial_resumes_from_checkpoint)."""
    spec_file = tmp_path / "bug.yaml"
    spec_file.write_text("name: bug\nscale: smoke\nbase: {env: FetchReach-v4, method: her, epochs: 3, cycles: 1, "
                         "batches: 2, test_rollouts: 1}\nmax_failures: 3\n")
    attempts = tmp_path / "attempts.txt"
    results = build_tuner(load_spec(spec_file), str(tmp_path / "results"), extra_config={"_attempts": str(attempts)},
                          verbose=0, trainable=bug_trial).fit()
    assert len(results) == 1 and results[0].error is not None
    assert attempts.read_text().count("epoch 2") == 1, "retried a deterministic error"
    assert "ValueError: a bug of the trial's own code" in str(results[0].metrics.get(T.FATAL_ERROR))


def test_run_exits_1_after_a_trial_error(ray_start_2_cpus, tmp_path, capsys, monkeypatch):
    spec_file = tmp_path / "err.yaml"
    spec_file.write_text("name: err\nscale: smoke\nbase: {env: FetchReach-v4, epochs: 1}\nmax_failures: 0\n")
    monkeypatch.setattr(T, "train_trial", always_failing_trial)
    rc = run.main([str(spec_file), "--storage", str(tmp_path / "results"), "--verbose", "0"])
    err = capsys.readouterr().err
    assert rc == 1, err
    assert "error: trial " in err and "boom: a trial that cannot start" in err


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
    assert isinstance(parts["scheduler"], ASHAScheduler) and isinstance(parts["search_alg"].searcher, OptunaSearch)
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


def test_mlflow_tracker_offline(ray_start_2_cpus, tmp_path, monkeypatch):
    mlflow = pytest.importorskip("mlflow")
    monkeypatch.delenv("MLFLOW_ALLOW_FILE_STORE", raising=False)  # tracker_callback allows a named file: store
    spec_file = tmp_path / "tracked.yaml"
    spec_file.write_text("name: tracked\nscale: smoke\n"
                         "base: {env: FetchReach-v4, method: her, epochs: 2, cycles: 1, batches: 2, test_rollouts: 1}\n")
    spec = load_spec(spec_file)
    uri = f"file://{tmp_path}/mlruns"
    results = build_tuner(spec, str(tmp_path / "results"), verbose=0,
                          callbacks=[tracker_callback("mlflow", spec, uri)]).fit()
    assert results[0].error is None
    client = mlflow.tracking.MlflowClient(uri)
    exp = client.get_experiment_by_name("tracked")
    (r,) = client.search_runs([exp.experiment_id])
    history = client.get_metric_history(r.info.run_id, M.TEST_SUCCESS)
    assert [h.step for h in history] == [1, 2]
    (d,) = trial_dirs(tmp_path / "results/tracked")
    assert [h.value for h in history] == [float(x[M.TEST_SUCCESS]) for x in rows(d / "curves.csv")]
    assert r.data.params.get("sweep") == "tracked"


def _wandb_records(path: Path):
    """The records of an offline W&B run file (run-<id>.wandb): W&B's LevelDB-style log of
    wandb_internal_pb2.Record messages, 32 KiB blocks of 7-byte-headed chunks (what `wandb sync` reads)."""
    from wandb.proto import wandb_internal_pb2 as pb
    data = path.read_bytes()
    assert data[:4] == b":W&B", path
    pos, block, buf = 7, 32768, b""
    while pos + 7 <= len(data):
        if block - pos % block < 7:  # a block's tail too short for a header is padding
            pos += block - pos % block
            continue
        n, kind = int.from_bytes(data[pos + 4:pos + 6], "little"), data[pos + 6]
        buf += data[pos + 7:pos + 7 + n]
        pos += 7 + n
        if kind in (1, 4):  # FULL, or the LAST chunk of a record
            r = pb.Record()
            r.ParseFromString(buf)
            yield r
            buf = b""


def test_wandb_tracker_offline(ray_start_2_cpus, tmp_path, monkeypatch, capsys):
    """--tracker wandb with WANDB_MODE=offline: one offline run per trial, its history the trial's curve.
    Ray started before the variables were set, as on a cluster: the driver hands them to its loggers."""
    pytest.importorskip("wandb")
    for k, v in {"WANDB_MODE": "offline", "WANDB_DIR": str(tmp_path), "WANDB_SILENT": "true"}.items():
        monkeypatch.setenv(k, v)
    spec_file = tmp_path / "tracked.yaml"
    spec_file.write_text("name: tracked\nscale: smoke\n"
                         "base: {env: FetchReach-v4, method: her, epochs: 2, cycles: 1, batches: 2, test_rollouts: 1}\n")
    assert run.main([str(spec_file), "--storage", str(tmp_path / "results"), "--tracker", "wandb", "--verbose", "0"]) == 0
    capsys.readouterr()
    (run_file,) = tmp_path.glob("wandb/offline-run-*/run-*.wandb")
    records = list(_wandb_records(run_file))
    (r_run,) = [r.run for r in records if r.WhichOneof("record_type") == "run"]
    assert (r_run.project, r_run.run_group) == ("tracked", "tracked")
    # Tune's results are nested dicts ("test": {"success_rate": …}): W&B keeps the path as nested_key.
    history = {int(r.history.step.num): {i.key or "/".join(i.nested_key): json.loads(i.value_json)
                                         for i in r.history.item}
               for r in records if r.WhichOneof("record_type") == "history"}
    assert sorted(history) == [1, 2], history
    (d,) = trial_dirs(tmp_path / "results/tracked")
    assert [history[e][M.TEST_SUCCESS] for e in (1, 2)] == [float(x[M.TEST_SUCCESS]) for x in rows(d / "curves.csv")]
