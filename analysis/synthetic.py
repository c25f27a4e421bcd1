"""Write synthetic sweep folders with exactly the layout ``cher_sweep.run`` produces.

For tests and the load benchmark: a Tune experiment folder with ``experiment_state-*.json``,
``basic-variant-state-*.json``, ``sweep.json``, and per trial ``progress.csv``, ``params.json``,
``result.json``, a ``checkpoint_0000NN/`` folder, ``curves.csv``, ``provenance.json`` and
(optionally) selection snapshots. Values come from a ``curve(config, seed, epoch)`` callable, so
tests can write hand-chosen numbers.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from cher_sweep import metrics as M

METRIC_COLUMNS = (
    M.EPOCH, M.ENV_STEPS, M.GRAD_STEPS, M.TIME_S, M.TEST_SUCCESS, M.TRAIN_SUCCESS, M.TEST_MEAN_Q,
    M.LAMBDA, M.PROX_SELECTED, M.PROX_ALL, M.FL_SELECTED, M.FL_RANDOM,
)
PROVENANCE = M.PROVENANCE_COLUMNS
GOAL_DIM = {"FetchReach-v4": 3, "HandReach-v3": 15}
VERSIONS = {"python": "3.12.0", "torch": "2.13.0", "ray": "2.40.0", "gymnasium_robotics": "1.4.2",
            "mujoco": "3.3.7", "numpy": "2.4.6", "cher_sweep": "0.1.0"}
MIDPOINT = {"ddpg": math.inf, "her": 0.45, "herebp": 0.42, "cher": 0.35}  # fraction of epochs to reach 0.5


@dataclass
class TrialSpec:
    env: str = "FetchReach-v4"
    method: str = "her"
    seeds: Sequence[int] = (0,)
    cher: dict[str, Any] = field(default_factory=dict)  # variant, lambda0, eta, lambda_schedule, fixed_lambda, ...
    extra: dict[str, Any] = field(default_factory=dict)  # other train-config keys (nested dicts)
    workers: int = 1
    epochs_done: int | dict[int, int] | None = None  # None: all epochs; dict: per seed


def default_curve(cfg: dict[str, Any], seed: int, epoch: int) -> float:
    """A sigmoid learning curve whose midpoint depends on the method (and λ0), plus seed noise."""
    mid = MIDPOINT.get(cfg["method"], 0.5) * cfg["epochs"]
    if cfg["method"] == "cher" and cfg.get("lambda0") is not None:
        mid *= 1.0 + 0.2 * abs(float(cfg["lambda0"]) - 1.0) + 0.05 * float(cfg["lambda0"])
    rng = np.random.default_rng([seed, epoch, int(hashlib.md5(cfg["env"].encode()).hexdigest()[:6], 16)])
    v = 0.0 if math.isinf(mid) else 1.0 / (1.0 + math.exp(-(epoch - mid) / (0.1 * cfg["epochs"])))
    return float(np.clip(v + rng.normal(0, 0.04), 0.0, 1.0))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        if math.isnan(v):
            return ""
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(round(v, 6))
    return str(v)


def _goal_dim(env: str) -> int:
    return GOAL_DIM.get(env, 7)


def write_snapshot(path: Path, epoch: int, dg: int, rng: np.random.Generator, spread: float, C: int = 128) -> None:
    centre = np.array([1.34, 0.75, 0.53] + [0.0] * (dg - 3), np.float32)[:dg] if dg >= 3 else np.zeros(dg, np.float32)
    desired = (centre + rng.normal(0, 0.08, (C, dg))).astype(np.float32)
    candidates = (centre + rng.normal(0, 0.02 + 0.08 * spread, (C, dg))).astype(np.float32)
    d = np.linalg.norm(candidates[:, None] - desired[None], axis=-1).min(1)
    selected = np.zeros(C, bool)
    selected[np.argsort(d)[: C // 2]] = True
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, epoch=epoch, candidates=candidates, selected=selected, desired=desired)


def make_sweep(root: str | Path, name: str, trials: Sequence[TrialSpec], *, epochs: int = 10, scale: str = "laptop",
               curve: Callable[[dict[str, Any], int, int], float] = default_curve,
               snapshot_epochs: Sequence[int] = (), description: str = "synthetic sweep",
               tune_files: bool = True, seed: int = 0) -> Path:
    """Write ``root/name/`` with one trial folder per TrialSpec. Returns the sweep folder."""
    sweep = Path(root) / name
    sweep.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(seed)
    if tune_files:
        (sweep / "experiment_state-2025-01-01_00-00-00.json").write_text(json.dumps({"trial_data": [], "runner_data": {}}))
        (sweep / "basic-variant-state-2025-01-01_00-00-00.json").write_text("{}")
    (sweep / "sweep.json").write_text(json.dumps({
        "name": name, "description": description, "scale": scale, "spec_file": f"search_spaces/{name}.yaml",
        "spec": {"name": name, "seeds": sorted({s for t in trials for s in t.seeds})}, "versions": VERSIONS}))
    header = ",".join(PROVENANCE + METRIC_COLUMNS) + "\n"
    for n, t in enumerate(trials):
        trial_id = hashlib.md5(f"{name}{n}".encode()).hexdigest()[:5] + f"_{n:05d}"
        is_cher = t.method == "cher"
        ch = {"variant": "authors", "lambda0": 1.0, "eta": 1e-4, "lambda_schedule": "per_call_epoch_reset",
              "fixed_lambda": 1.0, **t.cher} if is_cher else {}
        tdir = sweep / f"train_{trial_id}_{n}_env={t.env},method={t.method}_2025-01-01_00-00-00"
        tdir.mkdir(exist_ok=True)
        lines, prog = [header], ["epoch,test/success_rate,trial_id,training_iteration\n"]
        cfgs = {}
        for s in t.seeds:
            cfg = {"env": t.env, "method": t.method, "seed": s, "scale": scale, "workers": t.workers, "epochs": epochs,
                   "cher": ch, **t.extra}
            cfgs[str(s)] = cfg
            # Like cher_sweep.sweep.trainable: a hash of the config without its seed, the same for every seed.
            gid = hashlib.sha1(json.dumps({k: v for k, v in cfg.items() if k != "seed"}, sort_keys=True,
                                          default=str).encode()).hexdigest()[:12]
            done = t.epochs_done if not isinstance(t.epochs_done, dict) else t.epochs_done.get(s)
            done = epochs if done is None else done
            ccfg = {"env": t.env, "method": t.method, "epochs": epochs, "lambda0": ch.get("lambda0"), "cher": ch}
            for e in range(1, done + 1):
                v = curve(ccfg, s, e)
                fixed = ch.get("fixed_lambda") if ch.get("lambda_schedule") == "fixed" else None  # as the trainable
                prov = [name, trial_id, gid, t.env, t.method, ch.get("variant"), ch.get("lambda0"), ch.get("eta"), fixed,
                        ch.get("lambda_schedule"), s, scale, t.workers, epochs]
                met = [e, e * 1000 * t.workers, e * 400, e * 12.5, v, min(1.0, v + 0.05), -1.5 + v,
                       (ch["lambda0"] + 0.1 * e) if is_cher else None,
                       0.2 + 0.01 * e if is_cher else None, 0.3 if is_cher else None,
                       0.5 if is_cher else None, 0.4 if is_cher else None]
                lines.append(",".join(_fmt(x) for x in prov + met) + "\n")
                prog.append(f"{e},{v:.4f},{trial_id},{e}\n")
            dg = _goal_dim(t.env)
            for e in snapshot_epochs:
                if e <= done and is_cher:
                    write_snapshot(tdir / f"seed_{s}" / "selection_snapshots" / f"epoch_{e:03d}.npz", e, dg, rng,
                                   spread=e / epochs)
        (tdir / "curves.csv").write_text("".join(lines))
        (tdir / "progress.csv").write_text("".join(prog))
        (tdir / "params.json").write_text(json.dumps({"train": cfgs[str(t.seeds[0])], "seeds": list(t.seeds)}))
        (tdir / "result.json").write_text("")
        (tdir / "checkpoint_000000").mkdir(exist_ok=True)
        (tdir / "provenance.json").write_text(json.dumps({
            "sweep": name, "trial_id": trial_id, "group_id": gid, "scale": scale, "workers": t.workers,
            "cher_variant": ch.get("variant"), "seeds": list(t.seeds), "train_configs": cfgs, "versions": VERSIONS}))
    return sweep


def paper_like(envs: Sequence[str] = ("FetchReach-v4",), methods: Sequence[str] = ("ddpg", "her", "herebp", "cher"),
               seeds: Sequence[int] = range(5)) -> list[TrialSpec]:
    """One trial per (env, method, seed), like a grid sweep (Fig. 2a / 3)."""
    return [TrialSpec(env=e, method=m, seeds=(s,)) for e in envs for m in methods for s in seeds]
