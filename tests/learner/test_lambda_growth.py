"""λ's pace as a per-epoch growth (config.CherConfig.eta_form): the same curriculum at every scale (B4)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cher_sweep.config import AUTHORS_ETA, AUTHORS_LAMBDA_GROWTH_PER_EPOCH, TrainConfig, lambda_steps_per_epoch
from cher_sweep.schema import ConfigError
from cher_sweep.learner.selection import Candidates, make_selector
from cher_sweep.learner.train import Learner, train_epoch


def _cands(rng, W, C=128, dg=3):
    g = rng.normal(size=(W, C, dg)).astype(np.float32)
    return Candidates(g=g, ag=g + 0.1, ag_next=g, desired=rng.normal(size=(W, C, dg)).astype(np.float32),
                      relabelled=rng.random((W, C)) < 0.8, episode=np.zeros((W, C), int), t=np.zeros((W, C), int))


def _lambdas(cfg: TrainConfig) -> tuple[float, float]:
    """(λ at the last sampler call of epoch 1, λ at the first call of epoch 2): a real selector driven
    through real select() calls in the loop's order (B2, B4)."""
    sel = make_selector(cfg, 50)
    rng = np.random.default_rng(0)
    dg = 3 if cfg.env.startswith("Fetch") else 15 if cfg.env.startswith("HandReach") else 7
    c = _cands(rng, 1, dg=dg)  # λ does not depend on the number of workers: one keeps thousands of calls cheap
    lam = math.nan
    for epoch in (1, 2):
        sel.on_epoch_start(epoch)
        for _cycle in range(cfg.cycles):
            sel.on_store(np.zeros((1, cfg.rollouts_per_worker), int), None)
            if epoch == 2:
                return lam, sel.lam
            sel.select(c, rng, for_normalizer=True)
            for _ in range(cfg.batches):
                lam = sel.lam
                sel.select(c, rng)
    raise AssertionError("unreachable")


# The reset schedule keeps the sawtooth (λ at every epoch's last call); the others, λ epoch to epoch.
# Envs whose laptop budget has fewer cycles than the paper's (HandReach's laptop budget is the paper's shape).
SCALED_ENVS = ("FetchReach-v4", "HandManipulatePenRotate-v1")


@pytest.mark.parametrize("env", SCALED_ENVS)
@pytest.mark.parametrize("schedule, which", [("per_call_epoch_reset", 0), ("per_call", 1), ("per_episode", 1)])
def test_lambda_per_epoch_is_the_same_at_paper_laptop_and_smoke_scale(schedule, which, env):
    got = {}
    for scale in ("paper", "laptop", "smoke"):
        cfg = TrainConfig.from_dict({"method": "cher", "env": env, "scale": scale,
                                     "cher": {"lambda0": 2.0, "lambda_schedule": schedule}})
        got[scale] = _lambdas(cfg)[which]
        assert cfg.cher.lambda_growth_per_epoch == AUTHORS_LAMBDA_GROWTH_PER_EPOCH
    assert got["paper"] == pytest.approx(2.0 * AUTHORS_LAMBDA_GROWTH_PER_EPOCH, rel=1e-12)
    assert got["laptop"] == pytest.approx(got["paper"], rel=1e-12)
    assert got["smoke"] == pytest.approx(got["paper"], rel=1e-12)
    # the per-call form does not survive scaling: that is what the per-epoch form is for
    per_call = TrainConfig.from_dict({"method": "cher", "env": env, "scale": "laptop",
                                      "cher": {"lambda0": 2.0, "lambda_schedule": schedule, "eta_form": "per_call"}})
    assert _lambdas(per_call)[which] < 0.9 * got["paper"]


@pytest.mark.parametrize("env", SCALED_ENVS)
def test_lambda_at_the_last_sampler_call_of_epoch_1_is_the_same_at_paper_and_laptop_scale(env):
    """The issue's test, for the authors' schedule (the default)."""
    paper, laptop = (TrainConfig.from_dict({"method": "cher", "env": env, "scale": s}) for s in
                     ("paper", "laptop"))
    assert laptop.cycles < paper.cycles
    assert _lambdas(paper)[0] == pytest.approx(_lambdas(laptop)[0], rel=1e-12)
    assert _lambdas(laptop)[0] == pytest.approx(AUTHORS_LAMBDA_GROWTH_PER_EPOCH, rel=1e-12)


def test_paper_scale_resolves_to_the_authors_eta_and_both_forms_are_recorded():
    paper = TrainConfig.from_dict({"method": "cher", "scale": "paper"})
    assert lambda_steps_per_epoch(paper) == 50 * 41 - 1
    assert paper.cher.eta == pytest.approx(AUTHORS_ETA, rel=1e-12)
    assert AUTHORS_LAMBDA_GROWTH_PER_EPOCH == pytest.approx(1.0001 ** 2049, rel=1e-12)
    laptop = TrainConfig.from_dict({"method": "cher", "scale": "laptop"})
    d = laptop.to_dict()["cher"]
    n = lambda_steps_per_epoch(laptop)
    assert n == laptop.cycles * (laptop.batches + 1) - 1
    assert d["eta_form"] == "per_epoch" and d["eta"] == pytest.approx(AUTHORS_LAMBDA_GROWTH_PER_EPOCH ** (1 / n) - 1)
    assert d["lambda_growth_per_epoch"] == AUTHORS_LAMBDA_GROWTH_PER_EPOCH
    per_call = TrainConfig.from_dict({"method": "cher", "scale": "laptop", "cher": {"eta_form": "per_call"}})
    assert per_call.cher.eta == AUTHORS_ETA
    assert per_call.cher.lambda_growth_per_epoch == pytest.approx(1.0001 ** n)
    for cfg in (paper, laptop, per_call):  # a resolved config round-trips
        assert TrainConfig.from_dict(cfg.to_dict()) == cfg


def test_steps_per_epoch_follow_the_budget():
    base = {"method": "cher", "cycles": 7, "batches": 3, "rollouts_per_worker": 2}
    assert lambda_steps_per_epoch(TrainConfig.from_dict(base)) == 7 * 4 - 1
    assert lambda_steps_per_epoch(TrainConfig.from_dict({**base, "cher": {"select_normalizer": False}})) == 7 * 3 - 1
    assert lambda_steps_per_epoch(TrainConfig.from_dict({**base, "cher": {"variant": "paper"}})) == 7 * 2
    assert lambda_steps_per_epoch(TrainConfig.from_dict({**base, "cher": {"lambda_schedule": "per_call"}})) == 7 * 4


def test_the_real_loop_makes_as_many_sampler_calls_as_counted():
    cfg = TrainConfig.from_dict({"method": "cher", "scale": "smoke", "epochs": 1, "cycles": 2, "batches": 3})
    learner = Learner(cfg)
    calls = []
    select = learner.selector.select

    def counting(*a, **k):
        calls.append(learner.selector.lam)
        return select(*a, **k)

    learner.selector.select = counting
    train_epoch(learner)
    assert len(calls) == lambda_steps_per_epoch(cfg) + 1
    assert calls[-1] == pytest.approx(cfg.cher.lambda0 * cfg.cher.lambda_growth_per_epoch, rel=1e-12)


@pytest.mark.parametrize("cher, key, says", [
    ({"eta": 1e-3}, "cher.eta", "only with cher.eta_form: per_call"),
    ({"eta_form": "per_call", "lambda_growth_per_epoch": 2.0}, "cher.lambda_growth_per_epoch",
     "only with cher.eta_form: per_epoch"),
    ({"lambda_growth_per_epoch": 0.5}, "cher.lambda_growth_per_epoch", "[1.0, inf)"),
    ({"eta_form": "per_epochs"}, "cher.eta_form", "did you mean 'per_epoch'"),
])
def test_mistakes_name_the_dotted_key(cher, key, says):
    with pytest.raises(ConfigError) as e:
        TrainConfig.from_dict({"method": "cher", "cher": cher}, source="x.yaml")
    assert str(e.value).startswith(f"x.yaml: {key}: got ") and says in str(e.value)
    assert "\n" not in str(e.value)


def test_one_lambda_per_epoch_cannot_grow_within_it():
    one_call = {"cycles": 1, "batches": 1, "cher": {"select_normalizer": False}}
    with pytest.raises(ConfigError, match="cher.lambda_growth_per_epoch"):
        TrainConfig.from_dict({"method": "cher", **one_call})
    # not CHER: nothing to resolve; the schedules without a reset grow from epoch to epoch, so one cycle is fine
    assert TrainConfig.from_dict({"method": "her", **one_call}).cher.eta == 0.0
    assert TrainConfig.from_dict({"method": "cher", "cycles": 1, "cher": {"variant": "paper"}}).cher.eta > 0
