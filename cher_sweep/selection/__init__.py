"""Hindsight selection strategies behind one interface (see ``base``)."""

from __future__ import annotations

from ..config import TrainConfig
from .base import Candidates, Selector

__all__ = ["Candidates", "Selector", "make_selector"]


def make_selector(cfg: TrainConfig, T: int) -> Selector:
    """The strategy for ``cfg.method``; T is the episode length."""
    if cfg.method in ("her", "ddpg"):
        return Selector()
    raise NotImplementedError(f"method {cfg.method!r} has no selector yet")
