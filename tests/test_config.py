import math

import pytest

from cher_sweep.config import SCALE_PRESETS, TrainConfig
from cher_sweep.schema import ConfigError
from cher_sweep.yamlutil import flatten, unflatten


def test_defaults_are_the_authors_code():
    c = TrainConfig.from_dict({})
    assert (c.ddpg.hidden, c.ddpg.layers, c.ddpg.polyak, c.ddpg.action_l2) == (256, 3, 0.95, 1.0)
    assert (c.batches, c.batch_size, c.rollouts_per_worker, c.test_rollouts) == (40, 64, 2, 10)
    assert (c.random_eps, c.noise_eps, c.replay_k) == (0.3, 0.2, 4)
    assert c.future_p == pytest.approx(0.8)
    assert c.cher.candidates == 128 and c.cher.selected == 64 and c.cher.m == 3
    assert c.cher.lambda_schedule == "per_call_epoch_reset"


def test_ddpg_method_has_no_relabelling():
    assert TrainConfig.from_dict({"method": "ddpg"}).future_p == 0.0


@pytest.mark.parametrize("env", ["HandReach-v3", "HandManipulatePenRotate-v1", "FetchReach-v4"])
@pytest.mark.parametrize("scale", ["paper", "laptop", "smoke"])
def test_scale_presets_change_budgets_only(scale, env):
    base = TrainConfig.from_dict({"env": env, "scale": "paper"}).to_dict()
    other = TrainConfig.from_dict({"env": env, "scale": scale}).to_dict()
    budget_keys = {k for fam in SCALE_PRESETS[scale].values() for k in fam} | {"scale"}
    changed = {k for k in base if base[k] != other[k]}
    # The per-call η is derived from the budget (cher.eta_form: per_epoch) so that λ's growth per
    # epoch, the algorithm's setting, stays the same; nothing else in the cher section may move.
    cher_changed = {k for k in base["cher"] if base["cher"][k] != other["cher"][k]}
    assert cher_changed <= {"eta"}
    assert other["cher"]["lambda_growth_per_epoch"] == base["cher"]["lambda_growth_per_epoch"]
    changed.discard("cher")
    assert changed <= budget_keys


def test_env_presets():
    assert TrainConfig.from_dict({"env": "HandManipulateBlockRotateXYZ-v1"}).cher.lambda0 == 0.0
    assert TrainConfig.from_dict({"env": "HandManipulateEggFull-v1"}).cher.lambda0 == 1.0
    assert TrainConfig.from_dict({"env": "HandReach-v3"}).workers == 20
    assert TrainConfig.from_dict({"env": "FetchReach-v4"}).workers == 1


def test_user_overrides_presets():
    c = TrainConfig.from_dict({"env": "HandManipulateBlockRotateXYZ-v1", "scale": "smoke",
                               "epochs": 7, "cher": {"lambda0": 0.5}})
    assert c.epochs == 7 and c.cher.lambda0 == 0.5 and c.cycles == 2


def test_paper_variant_sets_defaults_that_keys_can_flip():
    c = TrainConfig.from_dict({"cher": {"variant": "paper"}})
    assert c.cher.proximity == "rbf_to_desired" and c.cher.self_similarity
    assert c.cher.graph_k == 7  # ⌈log2 128⌉
    assert c.cher.lambda_schedule == "per_episode" and not c.cher.coverage_quirk
    c = TrainConfig.from_dict({"cher": {"variant": "paper", "proximity": "distance_penalty", "graph_k": 3}})
    assert c.cher.proximity == "distance_penalty" and c.cher.graph_k == 3


def test_inf_fixed_lambda():
    c = TrainConfig.from_dict({"cher": {"lambda_schedule": "fixed", "fixed_lambda": "inf"}})
    assert math.isinf(c.cher.fixed_lambda)


@pytest.mark.parametrize(
    "d, key, fragment",
    [
        ({"epocs": 3}, "epocs", "did you mean 'epochs'"),
        ({"cher": {"lamda0": 1}}, "cher.lamda0", "did you mean 'lambda0'"),
        ({"cher": {"lambda0": -1}}, "cher.lambda0", "[0.0, inf]"),
        ({"epochs": "ten"}, "epochs", "an integer"),
        ({"epochs": 2.5}, "epochs", "an integer"),
        ({"method": "cer"}, "method", "ddpg | her | cher | herebp"),
        ({"ddpg": {"polyak": 1.5}}, "ddpg.polyak", "[0.0, 1.0]"),
        ({"cher": {"selected": 200}}, "cher.selected", "≤ cher.candidates"),
        ({"cher": {"variant": "papr"}}, "cher.variant", "did you mean 'paper'"),
        ({"ddpg": 3}, "ddpg", "mapping"),
        ({"legacy_pen_reward": "yes"}, "legacy_pen_reward", "true or false"),
        ({"env": "Pong-v5"}, "env", "gymnasium-robotics"),
        ({"scale": "huge"}, "scale", "paper | laptop | smoke"),
    ],
)
def test_errors_name_the_dotted_key_and_what_is_allowed(d, key, fragment):
    with pytest.raises(ConfigError) as e:
        TrainConfig.from_dict(d, source="spec.yaml")
    msg = str(e.value)
    assert msg.startswith(f"spec.yaml: {key}: got ")
    assert fragment in msg
    assert "\n" not in msg


def test_flatten_roundtrip():
    d = TrainConfig.from_dict({"cher": {"lambda0": 0.25}}).to_dict()
    assert unflatten(flatten(d)) == d
    assert flatten(d)["cher.lambda0"] == 0.25


def test_config_is_frozen():
    c = TrainConfig.from_dict({})
    with pytest.raises(Exception):
        c.epochs = 3
