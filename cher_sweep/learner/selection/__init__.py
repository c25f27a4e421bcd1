"""Hindsight selection strategies behind one interface (see ``base``)."""

from __future__ import annotations

import numpy as np

from .. import seeding
from ...config import TrainConfig, env_family, rotation_slice_default
from .base import Candidates, Selector
from .cher import CherSelector
from .energy import HerebpSelector

__all__ = ["Candidates", "Selector", "CherSelector", "HerebpSelector", "make_selector"]


def make_selector(cfg: TrainConfig, T: int) -> Selector:
    """The strategy for ``cfg.method``; T is the episode length (not needed by any strategy yet)."""
    if cfg.method in ("her", "ddpg"):
        return Selector()
    if cfg.method == "cher":
        rotation = {"auto": rotation_slice_default(cfg.env), "rotation": True, "full": False}[cfg.cher.goal_slice]
        # A child of the run's "selection" seed: the selector's private statistics stream is
        # independent of the learner's selection generator (which drives the greedy draws).
        stats_seed: np.random.SeedSequence = seeding.stream_seed(cfg.seed, "selection").spawn(1)[0]
        return CherSelector(cfg.cher, rotation=rotation, stats_seed=stats_seed)
    if cfg.method == "herebp":
        # The rotational term is for the hand branch only (C4).
        return HerebpSelector(cfg.herebp, rotational=env_family(cfg.env) != "fetch")
    raise ValueError(f"method: got {cfg.method!r}; allowed: ddpg | her | cher | herebp")
