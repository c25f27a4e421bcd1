"""One configuration trained on several seeds inside one trial: the per-epoch aggregate a trial
reports (no Ray, no torch; cher_sweep.sweep.trainable reports it through Tune)."""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import metrics as M

# Metrics whose seed spread (seed_min/…, seed_max/…) is reported next to the median.
SPREAD_METRICS = (M.TEST_SUCCESS, M.TRAIN_SUCCESS, M.TEST_MEAN_Q)


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)


def aggregate(results: list[dict[str, Any]]) -> dict[str, Any]:
    """Per-seed epoch results (one dict per seed) → one flat dict.

    Every numeric key becomes its seed median (a value equal on every seed, like the epoch, is kept
    as it is, int stays int); SPREAD_METRICS also get ``seed_min/<name>`` and ``seed_max/<name>``.
    A non-numeric key keeps the first seed's value. Pruners and Optuna act on the median, so one
    lucky seed cannot carry a configuration."""
    keys: list[str] = []
    for r in results:
        keys += [k for k in r if k not in keys]
    out: dict[str, Any] = {}
    for k in keys:
        vals = [r[k] for r in results if k in r]
        if all(_is_number(v) for v in vals):
            out[k] = vals[0] if all(v == vals[0] for v in vals) else float(np.median(vals))
            if k in SPREAD_METRICS:
                out[f"seed_min/{k}"] = float(np.min(vals))
                out[f"seed_max/{k}"] = float(np.max(vals))
        else:
            out[k] = vals[0]
    return out
