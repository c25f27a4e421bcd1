"""The ablation specs carry their references: HER once per env and seed, and (Fig. 5) the curriculum CHER."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from cher_sweep.config import ENV_PRESETS
from cher_sweep.sweep.spec import load_spec

ROOT = Path(__file__).resolve().parents[2]
ABLATIONS = ["lambda0", "fixed_lambda", "eta", "fetchreach_lambda0", "fetchreach_fixed_lambda", "fetchreach_eta",
             "handreach_lambda0", "handreach_fixed_lambda", "handreach_eta"]


def _configs(spec):
    return [spec.train_config(p, s) for p, s in ((p, s) for p in spec.points for s in spec.seeds)]


@pytest.mark.parametrize("name", ABLATIONS)
def test_her_runs_once_per_env_and_seed(name):
    spec = load_spec(ROOT / "search_spaces" / f"{name}.yaml")
    cfgs = _configs(spec)
    her = Counter((c.env, c.seed) for c in cfgs if c.method == "her")
    envs = {c.env for c in cfgs}
    assert set(her) == {(e, s) for e in envs for s in spec.seeds}
    assert set(her.values()) == {1}
    if name.startswith("fetchreach"):
        assert envs == {"FetchReach-v4"}
    if name.startswith("handreach"):
        assert envs == {"HandReach-v3"}


@pytest.mark.parametrize("name", ["lambda0", "fixed_lambda", "eta"])
def test_the_four_hand_task_ablations_default_to_the_scale_they_learn_at(name):
    """Block, Egg and Pen learn at no laptop budget: the specs that hold them run at paper scale unless told."""
    spec = load_spec(ROOT / "search_spaces" / f"{name}.yaml")
    assert spec.scale == "paper"
    assert any(c.env.startswith("HandManipulate") for c in _configs(spec))


@pytest.mark.parametrize("name", ["fixed_lambda", "fetchreach_fixed_lambda", "handreach_fixed_lambda"])
def test_fixed_lambda_includes_the_curriculum_cher(name):
    spec = load_spec(ROOT / "search_spaces" / f"{name}.yaml")
    cfgs = [c for c in _configs(spec) if c.method == "cher"]
    curriculum = Counter((c.env, c.seed) for c in cfgs if c.cher.lambda_schedule == "per_call_epoch_reset")
    # where the authors' λ0 is 0 (BlockRotateXYZ: config.ENV_PRESETS) the curriculum is fixed λ = 0, one
    # configuration (config.constant_lambda), trained once as the grid's fixed-0 point
    constant = {e for e, d in ENV_PRESETS.items() if d.get("cher", {}).get("lambda0") == 0.0}
    envs = {c.env for c in cfgs}
    assert set(curriculum.values()) == {1} and len(curriculum) == len(envs - constant) * len(spec.seeds)
    assert spec.merged == len(envs & constant)
    fixed = {c.cher.fixed_lambda for c in cfgs if c.cher.lambda_schedule == "fixed"}
    assert fixed == {0.0, 0.1, 1.0, 10.0, float("inf")}


@pytest.mark.parametrize("name", ["eta", "fetchreach_eta"])
def test_eta_grid_is_the_growth_per_epoch_of_the_paper_scale_etas(name):
    for scale in ("paper", "laptop"):
        spec = load_spec(ROOT / "search_spaces" / f"{name}.yaml", scale=scale)
        etas = sorted({c.cher.eta for c in _configs(spec) if c.method == "cher"})
        growth = sorted({c.cher.lambda_growth_per_epoch for c in _configs(spec) if c.method == "cher"})
        assert growth == pytest.approx([1.0, 1.0207, 1.2274, 7.752, 7.153e8])
        if scale == "paper":
            assert etas == pytest.approx([0, 1e-5, 1e-4, 1e-3, 1e-2], rel=1e-3)
