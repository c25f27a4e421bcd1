"""The sweep layer without Ray: duplicate grid points, stop keys, resources, seeds_per_trial, the
folder rules, strict JSON for λ = ∞, the seed-group aggregate and the --dry-run formula."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from cher_sweep import metrics as M
from cher_sweep.sweep import run, storage
from cher_sweep.schema import ConfigError
from cher_sweep.sweep.plan import LOOP_OVERHEAD, _Rates, estimate_seconds, plan
from cher_sweep.sweep.seed_groups import aggregate
from cher_sweep.sweep.spec import heldout_spec, load_spec

ROOT = Path(__file__).resolve().parents[2]


def write(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


# ---- duplicate grid points -------------------------------------------------------------

def test_her_is_trained_once_per_seed_across_cher_keys(tmp_path, capsys):
    p = write(tmp_path, """
        name: dup
        scale: smoke
        base: {env: FetchReach-v4}
        grid:
          method: [her, cher]
          cher.lambda0: [0, 0.1, 1, 10, 100]
        seeds: 3
    """)
    spec = load_spec(p)
    methods = [spec.train_config(q, 0).method for q in spec.points]
    assert methods.count("her") == 1 and methods.count("cher") == 5
    assert spec.merged == 4 and len(spec.trials()) == 6 * 3
    assert run.main([str(p), "--dry-run", "--set", "epochs=1"]) == 0
    err = capsys.readouterr().err
    notes = [line for line in err.splitlines() if "merged" in line]
    assert len(notes) == 1 and notes[0].startswith("note: 4 grid point(s) merged") and "6 configurations" in notes[0]


def test_points_equal_after_overrides_merge(tmp_path):
    p = write(tmp_path, """
        name: dup2
        scale: smoke
        grid:
          - {cher.lambda0: [1]}
          - {epochs: [3]}
    """)
    assert len(load_spec(p).points) == 2
    spec = load_spec(p, sets=["epochs=3", "method=cher", "cher.lambda0=1"])  # both points are now the same run
    assert spec.merged == 1 and len(spec.points) == 1


# ---- stop keys, resources, seeds_per_trial ---------------------------------------------

def test_stop_keys_are_checked(tmp_path):
    p = write(tmp_path, "name: t\nscale: smoke\nstop: {test/succes_rate: 0.9}\n")
    with pytest.raises(ConfigError) as e:
        load_spec(p)
    assert e.value.key == "stop.test/succes_rate" and "did you mean 'test/success_rate'" in str(e.value)
    for key in ("test/success_rate", "seed_min/test/success_rate", "time_total_s", "training_iteration"):
        assert load_spec(write(tmp_path, f"name: t\nscale: smoke\nstop: {{{key}: 1}}\n")).stop == {key: 1}


def test_more_than_one_cpu_per_trial_is_rejected(tmp_path, capsys):
    p = write(tmp_path, "name: t\nscale: smoke\nresources: {cpu: 2}\n")
    assert run.main([str(p), "--dry-run"]) == 2
    line = capsys.readouterr().err.strip()
    assert line.startswith(f"error: {p}: resources.cpu: got 2; allowed: a number in (0, 1]")
    assert load_spec(write(tmp_path, "name: t\nscale: smoke\nresources: {cpu: 0.5}\n")).resources["cpu"] == 0.5


SEARCH = """
name: s
scale: smoke
base: {method: cher}
seeds: [0, 1, 2, 3, 4]
search:
  num_samples: 4
  seeds_per_trial: 2
  space:
    cher.lambda0: {type: loguniform, low: 0.01, high: 10}
"""


def test_seeds_per_trial_dropping_seeds_warns(tmp_path, capsys):
    p = write(tmp_path, SEARCH)
    spec = load_spec(p)
    assert len(spec.warnings) == 1 and "seeds [2, 3, 4] of `seeds` are not trained" in spec.warnings[0]
    assert spec.search.heldout_seeds == (2, 3, 4)
    run.main([str(p), "--dry-run", "--set", "epochs=1"])
    assert spec.warnings[0] in capsys.readouterr().err
    full = load_spec(write(tmp_path, SEARCH.replace("seeds_per_trial: 2", "seeds_per_trial: 5"), "full.yaml"))
    assert full.warnings == () and full.search.heldout_seeds == ()


def test_heldout_follow_up_is_a_valid_spec(tmp_path):
    spec = load_spec(write(tmp_path, SEARCH), sets=["epochs=2"])
    follow = heldout_spec(spec, {"cher.lambda0": 0.37})
    f = write(tmp_path, json.dumps(follow), "follow.yaml")  # JSON is YAML
    fs = load_spec(f)
    assert fs.seeds == [2, 3, 4] and fs.search is None
    lams = sorted(fs.train_config(q, 2).cher.lambda0 for q in fs.points)
    assert lams == [0.37, load_spec(write(tmp_path, SEARCH)).train_config({}, 0).cher.lambda0]
    assert all(fs.train_config(q, 2).epochs == 2 for q in fs.points), "--set values carry over"


# ---- the folder of a new sweep -------------------------------------------------------

GOOD = "name: t\nscale: smoke\nbase: {env: FetchReach-v4, epochs: 1}\n"


def test_folder_holding_a_sweep_is_refused(tmp_path, capsys):
    p = write(tmp_path, GOOD)
    exp = tmp_path / "results" / "t"
    exp.mkdir(parents=True)
    (exp / "sweep.json").write_text("{}")
    assert run.main([str(p), "--storage", str(tmp_path / "results")]) == 2  # before Ray starts
    err = capsys.readouterr().err.strip()
    assert err == f"error: {exp} already holds a sweep; pass --resume to continue it or --overwrite to start again"
    assert (exp / "sweep.json").exists()


def test_overwrite_deletes_only_a_sweep(tmp_path):
    exp = tmp_path / "t"
    (exp / "half_trial").mkdir(parents=True)
    (exp / "half_trial" / "curves.csv").write_text("epoch\n1\n")  # no sweep.json, no Tune state
    with pytest.raises(storage.NotASweepFolder, match="--overwrite deletes only a sweep's folder"):
        storage.prepare_new(str(exp), overwrite=True)
    with pytest.raises(storage.NotASweepFolder, match="a new sweep does not write into it"):
        storage.prepare_new(str(exp), overwrite=False)
    assert (exp / "half_trial" / "curves.csv").read_text() == "epoch\n1\n"
    (exp / "half_trial" / "params.json").write_text("{}")  # a Tune trial folder: Tune's state
    storage.prepare_new(str(exp), overwrite=True)
    assert exp.exists() and not list(exp.iterdir())  # emptied, not removed: the driver's lock lives there
    storage.prepare_new(str(exp), overwrite=False)  # empty: fine
    exp.rmdir()
    storage.prepare_new(str(exp), overwrite=False)  # nothing there: fine
    exp.mkdir()
    (exp / "experiment_state-2026.json").write_text("{}")
    with pytest.raises(storage.FolderInUse):
        storage.prepare_new(str(exp), overwrite=False)
    (exp / ".driver.lock").write_text("{}")  # the lock is the driver's own: kept
    storage.prepare_new(str(exp), overwrite=True)
    assert [p.name for p in exp.iterdir()] == [".driver.lock"]


@pytest.mark.parametrize("overwrite", [False, True])
def test_a_folder_that_is_no_sweep_is_neither_deleted_nor_written_into(tmp_path, capsys, overwrite):
    """The reported case: `name: victim` and --storage pointing at a folder that has a victim/."""
    p = write(tmp_path, GOOD.replace("name: t", "name: victim"))
    victim = tmp_path / "victim"
    (victim / "sub").mkdir(parents=True)
    (victim / "precious.txt").write_text("keep me")
    (victim / "sub" / "more.txt").write_text("and me")
    argv = [str(p), "--storage", str(tmp_path)] + (["--overwrite"] if overwrite else [])
    assert run.main(argv) == 2  # before Ray starts
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"error: {victim} ") and "holds no sweep" in err, err
    assert sorted(str(f.relative_to(victim)) for f in victim.rglob("*")) == ["precious.txt", "sub", "sub/more.txt"]
    assert (victim / "precious.txt").read_text() == "keep me"


@pytest.mark.parametrize("case", ["a-file", "under-a-file"])
def test_a_storage_that_cannot_be_a_folder_is_one_line_naming_the_flag(tmp_path, capsys, case):
    p = write(tmp_path, GOOD)
    (tmp_path / "f").write_text("not a folder")
    storage_arg = tmp_path / "f" if case == "a-file" else tmp_path / "f" / "results"
    for flags in ([], ["--resume"], ["--overwrite"], ["--dry-run"]):
        assert run.main([str(p), "--storage", str(storage_arg), *flags]) == 2  # before Ray starts
        err = capsys.readouterr().err.strip()
        why = "not a folder" if case == "a-file" else f"{tmp_path / 'f'} is not a folder"
        assert err == f"error: --storage {storage_arg}: {why}; allowed: a folder this user can create or write", err
    assert (tmp_path / "f").read_text() == "not a folder"


@pytest.mark.parametrize("dry_run", [False, True])
def test_resume_with_overwrite_is_refused_in_one_line(tmp_path, capsys, dry_run):
    p = write(tmp_path, GOOD)
    argv = [str(p), "--storage", str(tmp_path / "results"), "--resume", "--overwrite"] + (["--dry-run"] if dry_run else [])
    assert run.main(argv) == 2  # before Ray starts, and before --dry-run prices anything
    out, err = capsys.readouterr()
    assert err.strip() == "error: --resume and --overwrite exclude each other" and "trials" not in out
    assert not (tmp_path / "results").exists()


BAD_FLAGS = [pytest.param(["--tracker", "wandb"], id="tracker-not-installed"),
             pytest.param(["--num-cpus", "0"], id="num-cpus")]


@pytest.mark.parametrize("bad", BAD_FLAGS)
def test_a_bad_flag_with_overwrite_leaves_the_sweep_intact(tmp_path, capsys, monkeypatch, bad):
    if bad[0] == "--tracker":  # the dev extra installs wandb: this machine is made one without it
        find_spec = importlib.util.find_spec
        monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "wandb" else find_spec(name, *a))
    p = write(tmp_path, GOOD)
    exp = tmp_path / "results" / "t"
    (exp / "trial_1").mkdir(parents=True)
    files = {exp / "sweep.json": "{}", exp / "experiment_state-2026.json": "{}",
             exp / "trial_1" / "params.json": "{}", exp / "trial_1" / "curves.csv": "epoch\n1\n"}
    for f, text in files.items():
        f.write_text(text)
    assert run.main([str(p), "--storage", str(tmp_path / "results"), "--overwrite", *bad]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: ") and bad[0] in err, err
    assert {f: f.read_text() for f in files} == files
    assert sorted(f.name for f in exp.rglob("*")) == sorted([f.name for f in files] + ["trial_1"])
    assert run.main([str(p), "--storage", str(tmp_path / "results"), "--dry-run", *bad]) == 2  # not priced
    out, err = capsys.readouterr()
    assert "\n" not in err.strip() and bad[0] in err and "trials" not in out, (out, err)


# ---- λ = ∞ in JSON -----------------------------------------------------------------------

def _strict_loads(text: str):
    def refuse(name):
        raise ValueError(f"not strict JSON: {name}")
    return json.loads(text, parse_constant=refuse)


def test_inf_is_strict_json_and_reads_back(tmp_path):
    obj = {"cher": {"fixed_lambda": math.inf, "lambda0": 1.0}, "xs": [-math.inf, math.nan]}
    back = _strict_loads(M.to_json(obj))
    assert back == {"cher": {"fixed_lambda": "inf", "lambda0": 1.0}, "xs": ["-inf", None]}
    assert M.from_strict(back)["cher"]["fixed_lambda"] == math.inf
    # The training config and the analysis read it back as ∞.
    from cher_sweep.config import TrainConfig
    cfg = TrainConfig.from_dict({"method": "cher", "cher": {"lambda_schedule": "fixed", "fixed_lambda": "inf"}})
    assert cfg.cher.fixed_lambda == math.inf
    from analysis.load import _read_json
    (tmp_path / "provenance.json").write_text(M.to_json({"train_configs": {"0": cfg.to_dict()}}))
    _strict_loads((tmp_path / "provenance.json").read_text())
    assert _read_json(tmp_path / "provenance.json")["train_configs"]["0"]["cher"]["fixed_lambda"] == math.inf


def test_sweep_json_of_fixed_lambda_is_strict(tmp_path):
    spec = load_spec(ROOT / "search_spaces/fixed_lambda.yaml")
    path = storage.write_sweep_json(spec, str(tmp_path))
    rec = _strict_loads(Path(path).read_text())
    assert "inf" in json.dumps(rec["spec"]["grid"])


# ---- the seed-group aggregate (no Ray) -------------------------------------------------

def test_aggregate_of_three_skewed_seeds():
    seeds = [{M.EPOCH: 4, M.TEST_SUCCESS: 0.0, M.TEST_MEAN_Q: -3.0, M.ENV_STEPS: 800, "note": "a"},
             {M.EPOCH: 4, M.TEST_SUCCESS: 0.1, M.TEST_MEAN_Q: -2.5, M.ENV_STEPS: 800, "note": "b"},
             {M.EPOCH: 4, M.TEST_SUCCESS: 0.9, M.TEST_MEAN_Q: -0.5, M.ENV_STEPS: 800, "note": "c"}]
    a = aggregate(seeds)
    assert a[M.TEST_SUCCESS] == pytest.approx(0.1)  # the median; the mean would be 0.333
    assert (a[f"seed_min/{M.TEST_SUCCESS}"], a[f"seed_max/{M.TEST_SUCCESS}"]) == (0.0, 0.9)
    assert a[M.TEST_MEAN_Q] == -2.5 and a[f"seed_max/{M.TEST_MEAN_Q}"] == -0.5
    assert a[M.EPOCH] == 4 and isinstance(a[M.EPOCH], int) and a[M.ENV_STEPS] == 800
    assert a["note"] == "a" and f"seed_min/{M.ENV_STEPS}" not in a


def test_aggregate_and_spec_modules_import_neither_ray_nor_torch():
    code = ("import sys, cher_sweep.sweep.seed_groups, cher_sweep.sweep.spec, cher_sweep.sweep.storage, cher_sweep.sweep.plan; "
            "print(sorted(m for m in ('ray', 'torch') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, check=True)
    assert out.stdout.strip() == "[]"


# ---- --dry-run: the estimate is its stated formula of the rates -------------------------

class _GivenRates(_Rates):
    """The real _Rates with its per-call times given instead of measured."""

    def __init__(self, times):
        super().__init__()
        self.times = times

    def measure(self, cfg):
        from cher_sweep.learner.envs import env_spec
        self._spec = {cfg.env: env_spec(cfg.env)}
        return self.times[cfg.method]


def test_dry_run_estimate_follows_its_formula(tmp_path):
    spec = load_spec(write(tmp_path, """
        name: f
        scale: smoke
        base: {env: FetchReach-v4, epochs: 3, cycles: 4, batches: 5, test_rollouts: 2}
        grid: {method: [her, cher]}
        seeds: 2
    """))
    times = {"her": (1e-4, 2e-4, 3e-3, 0.0), "cher": (1e-4, 2e-4, 3e-3, 7e-3)}
    budgets, _ = plan(spec, rates=_GivenRates(times))
    T = 50
    for b in budgets:
        cfg = spec.train_config(b.point, b.seeds[0])
        t_step, t_act, t_upd, t_sel = times[cfg.method]
        E, C, R, B, n = 3, 4, 2, 5, cfg.n_envs
        sel = E * C * (B + (1 if cfg.cher.select_normalizer else 0)) * t_sel if cfg.method == "cher" else 0.0
        expected = LOOP_OVERHEAD * (E * (C + R) * T * (n * t_step + t_act) + E * C * B * t_upd + sel)
        assert b.seconds == pytest.approx(expected * len(b.seeds), rel=1e-12)
        assert estimate_seconds(cfg, T, *times[cfg.method]) * len(b.seeds) == pytest.approx(b.seconds)
    by = {b.method: b.seconds for b in budgets}
    assert by["cher"] > by["her"]


def test_seeds_option_replaces_the_spec_seeds_and_is_recorded(tmp_path, capsys):
    from cher_sweep.sweep.storage import sweep_record
    p = write(tmp_path, "name: t\nscale: smoke\ngrid: {method: [her, cher]}\nseeds: 5\n")
    assert run.parse_seeds("3") == 3 and run.parse_seeds("4,7") == [4, 7] and run.parse_seeds(None) is None
    assert run.parse_seeds("7,") == [7] and run.parse_seeds("0,") == [0]  # one seed by name (analysis.decide)
    spec = load_spec(p, seeds=run.parse_seeds("3"))
    assert spec.seeds == [0, 1, 2] and len(spec.trials()) == 6
    assert sweep_record(spec)["spec"]["seeds"] == 3          # sweep.json shows the seeds that ran
    assert load_spec(p, seeds=[4, 7]).seeds == [4, 7]
    assert load_spec(p).seeds == [0, 1, 2, 3, 4]
    for bad, msg in (("x", "--seeds: got 'x'"), ("0", "--seeds: got 0"), ("2,2", "--seeds: got [2, 2]")):
        assert run.main([str(p), "--dry-run", "--seeds", bad]) == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("error: command line: " + msg) and len(err.splitlines()) == 1, err
