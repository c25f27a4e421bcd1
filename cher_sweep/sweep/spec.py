"""Sweep specs: YAML → a validated SweepSpec (no Ray, no torch).

A spec (docs/sweeps.md; one per experiment in search_spaces/):

    name: lambda0                      # folder under the storage: <storage>/<name>/
    description: Fig. 4 ...
    scale: laptop                      # paper | laptop | smoke (budget preset; --scale overrides)
    base: {method: cher, epochs: 10}   # training-config overrides, nested or dotted keys
    grid:                              # dotted keys → lists; the cross product
      env: [HandReach-v3, HandManipulatePenRotate-v1]
      cher.lambda0: [0, 0.1, 1]
    # or a list of such mappings: the union of their cross products (one switch at a time)
    seeds: [0, 1, 2, 3, 4]             # or a count: 5 → 0..4
    resources: {cpu: 1, gpu: 0}        # per trial (cpu ≤ 1: a learner runs on one thread)
    stop: {time_total_s: 3600}         # Tune stop criteria (result key → threshold; keys checked)
    max_failures: 3                    # retries from the last checkpoint
    checkpoint_every: 1                # epochs between checkpoints (paper-scale hand trials: ~4 GB each)
    search:                            # instead of grid: Optuna TPE over seed groups
      algorithm: optuna
      metric: test/success_rate
      mode: max
      num_samples: 16
      seeds_per_trial: 3
      pruner: asha                     # asha | median | none
      grace_period: 2                  # epochs before pruning may act
      max_concurrent: 2                # suggestions at once (default: what the CPUs allow)
      heldout_seeds: [3, 4]            # the follow-up's seeds (default: the seeds the search leaves out)
      space:
        cher.lambda0: {type: loguniform, low: 0.01, high: 10}
        cher.lambda_growth_per_epoch: {type: choice, values: [1.0, 1.227, 10.0]}

Everything is validated before Ray starts: every grid point and both ends of every search
range go through TrainConfig.from_dict. An error is one line naming the file, the dotted
key, the bad value and what is allowed (ConfigError / SpecError). Grid points that give the same
training config (canonical_config: another method's section dropped) are merged, the first kept.

cher_sweep.sweep.tuner turns a SweepSpec into a Tuner; cher_sweep.sweep.plan prices it (--dry-run).
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from .. import metrics as M
from ..config import (MAX_SEED, ConfigError, TrainConfig, YAMLTooBig, _deep_merge, _suggest, flatten, group_id,
                     train_dict, load_yaml, unflatten)
from ..config import parse_sets as config_parse_sets
from .seed_groups import SPREAD_METRICS


class SpecError(ValueError):
    """A spec problem that is not about one key (missing file, invalid YAML): one line."""


SPEC_KEYS = ("name", "description", "scale", "base", "grid", "seeds", "resources", "stop", "max_failures",
             "checkpoint_every", "search")
SEARCH_KEYS = ("algorithm", "metric", "mode", "num_samples", "space", "seeds_per_trial", "pruner", "grace_period",
               "reduction_factor", "seed", "max_concurrent", "heldout_seeds")
SPACE_TYPES = ("uniform", "loguniform", "int", "choice")
PRUNERS = ("asha", "median", "none")
SCALES = ("paper", "laptop", "smoke")
# Keys that belong to the sweep, not to a training config (set them with the spec's own keys).
RESERVED = {"seed": "seeds", "scale": "scale"}
METRIC_NAMES = tuple(v for k, v in vars(M).items() if k.isupper() and isinstance(v, str))
# What a trial reports besides the metrics: the seed spread (cher_sweep.sweep.seed_groups) and the counters
# Tune adds to every result (ray.tune.result's AUTO_RESULT_KEYS; tests/test_sweep_tuner.py checks this list).
SPREAD_NAMES = tuple(f"seed_{b}/{m}" for m in SPREAD_METRICS for b in ("min", "max"))
TUNE_RESULT_KEYS = ("training_iteration", "time_total_s", "time_this_iter_s", "time_since_restore",
                    "iterations_since_restore", "timesteps_total", "timesteps_since_restore", "episodes_total")
STOP_KEYS = METRIC_NAMES + SPREAD_NAMES + TUNE_RESULT_KEYS
# The most trials a spec may expand to (grid points × seeds, or a search's num_samples): generous
# (the paper's largest sweep is a few hundred), and small enough that listing them costs seconds.
MAX_TRIALS = 100_000
_TRIALS_ALLOWED = f"allowed: at most {MAX_TRIALS:,} trials (cher_sweep.sweep.spec.MAX_TRIALS)"
_SEEDS_ALLOWED = f"allowed: a list of integers ≥ 0 and ≤ 2**32 - 1, or a count ≥ 1 and ≤ {MAX_TRIALS:,}"

@dataclass(frozen=True)
class SearchSpec:
    algorithm: str
    metric: str
    mode: str
    num_samples: int
    space: dict[str, dict[str, Any]]
    seeds_per_trial: int
    pruner: str
    grace_period: int
    reduction_factor: int
    seed: int
    max_concurrent: int | None = None       # suggestions trained at once (None: as many as the CPUs allow)
    heldout_seeds: tuple[int, ...] = ()     # the follow-up's seeds: best configuration vs the defaults


@dataclass(frozen=True)
class SweepSpec:
    name: str
    description: str
    scale: str
    base: dict[str, Any]                 # nested training-config overrides
    points: list[dict[str, Any]]         # grid points, flat dotted keys ([{}] without a grid)
    seeds: list[int]
    resources: dict[str, float]
    stop: dict[str, float]
    max_failures: int
    search: SearchSpec | None
    checkpoint_every: int = 1                # epochs between checkpoints (the last epoch always has one)
    overrides: dict[str, Any] = field(default_factory=dict)  # --set, nested
    spec_file: str = ""
    raw: dict[str, Any] = field(default_factory=dict)        # the parsed YAML
    merged: int = 0                          # grid points dropped as duplicates of an earlier training config
    warnings: tuple[str, ...] = ()           # one line each, for the CLI to print

    @property
    def trial_seed_groups(self) -> list[list[int]]:
        """Grid: one seed per trial. Search: every trial trains the same first seeds_per_trial seeds."""
        if self.search is None:
            return [[s] for s in self.seeds]
        return [self.seeds[: self.search.seeds_per_trial]]

    def train_config(self, point: Mapping[str, Any], seed: int) -> TrainConfig:
        return TrainConfig.from_dict(train_dict(self.base, point, self.overrides, self.scale, seed))

    def trials(self) -> list[tuple[dict[str, Any], list[int]]]:
        """Grid mode: (point, seeds) of every trial, in order. Search mode: one entry per sample
        with the base point (the searched keys are unknown until Optuna suggests them)."""
        if self.search is None:
            return [(p, [s]) for p in self.points for s in self.seeds]
        return [({}, self.trial_seed_groups[0]) for _ in range(self.search.num_samples)]


# --------------------------------------------------------------------------------------
# loading and validation


def _err(key: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(key, value, allowed)


def parse_sets(sets: list[str]) -> dict[str, Any]:
    """['cher.lambda0=0.5', 'epochs=3'] → nested dict; values parsed as YAML; the spec's own keys refused."""
    flat = config_parse_sets(sets)
    for k, v in flat.items():
        if k in RESERVED:
            raise ConfigError(k, v, f"not a --set key; use the spec's `{RESERVED[k]}` "
                              + ("or --scale" if k == "scale" else "list"), source="--set")
    return unflatten(flat)


def _read_yaml(path: Path) -> Any:
    if not path.is_file():
        raise SpecError(f"{path}: no such file")
    try:
        return load_yaml(path.read_text())
    except YAMLTooBig as e:
        raise SpecError(f"{path}: {e}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(e, "problem", None) or str(e).splitlines()[0]
        raise SpecError(f"{path}: invalid YAML{where}: {problem}") from None


def _matches(key: str, flat: Mapping[str, Any]) -> bool:
    """Whether a TrainConfig error about ``key`` comes from one of these flat dotted keys."""
    key = re.sub(r"\[\d+\]$", "", key)
    return any(k == key or k.startswith(key + ".") or key.startswith(k + ".") for k in flat)


def _attribute(e: ConfigError, layers: list[tuple[str, str | None, Mapping[str, Any]]], source: str) -> ConfigError:
    """Say which layer of the spec a TrainConfig error comes from: '--set', 'grid.' or 'base.'.

    layers: (key prefix, source override or None, flat dict) in priority order."""
    for prefix, src, flat in layers:
        if _matches(e.key, flat):
            return ConfigError(prefix + e.key, e.value, e.allowed, src or source)
    return ConfigError(e.key, e.value, e.allowed, source)


def _validate_train(d: dict[str, Any], envs_checked: set[str]) -> TrainConfig:
    """TrainConfig.from_dict plus the env registry check (gymnasium; no Ray). Raises ConfigError."""
    from ..learner.envs import check_env_id  # noqa: PLC0415
    cfg = TrainConfig.from_dict(d)
    if cfg.env not in envs_checked:
        check_env_id(cfg.env)
        envs_checked.add(cfg.env)
    return cfg


def _check_mapping(key: str, v: Any, what: str = "a mapping") -> dict:
    if not isinstance(v, Mapping):
        raise _err(key, v, f"allowed: {what}")
    return dict(v)


def _number(key: str, v: Any, lo: float | None = None, lo_open: bool = False) -> float:
    if isinstance(v, str) and v.strip().lower() in ("inf", ".inf", "+inf"):
        v = math.inf
    if isinstance(v, bool) or not isinstance(v, (int, float)) or (isinstance(v, float) and math.isnan(v)):
        raise _err(key, v, "allowed: a number")
    if lo is not None and (v <= lo if lo_open else v < lo):
        raise _err(key, v, f"allowed: a number {'>' if lo_open else '≥'} {lo:g}")
    return v


def _int(key: str, v: Any, lo: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise _err(key, v, f"allowed: an integer ≥ {lo}")
    return v


def _frozen(v: Any) -> Any:
    """A hashable stand-in for a YAML value that is equal where the values are equal (1 == 1.0)."""
    if isinstance(v, Mapping):
        return frozenset((k, _frozen(x)) for k, x in v.items())
    if isinstance(v, list):
        return tuple(_frozen(x) for x in v)
    return v


def _grid_points(grid: Any) -> list[dict[str, Any]]:
    blocks = grid if isinstance(grid, list) else [grid]
    if isinstance(grid, list) and not grid:
        raise _err("grid", grid, "allowed: a mapping of dotted keys to non-empty lists, or a list of such "
                   "mappings (omit grid for a single configuration)")
    points: list[dict[str, Any]] = []
    seen: set[frozenset] = set()
    total = 0
    for i, block in enumerate(blocks):
        where = f"grid[{i}]" if isinstance(grid, list) else "grid"
        block = _check_mapping(where, block, "a mapping of dotted keys to non-empty lists")
        if not block:
            raise _err(where, block, "allowed: a mapping of dotted keys to non-empty lists "
                       "(omit grid for a single configuration)")
        flat = flatten(block)
        for k, vals in flat.items():
            if k in RESERVED:
                raise _err(f"{where}.{k}", vals, f"not a grid key; use the spec's `{RESERVED[k]}`")
            if not isinstance(vals, list) or not vals:
                raise _err(f"{where}.{k}", vals, "allowed: a non-empty list of values")
        keys = list(flat)
        total += math.prod(len(flat[k]) for k in keys)  # counted before the product is built
        if total > MAX_TRIALS:
            raise _err(where, f"{total:,} grid points", _TRIALS_ALLOWED)
        for combo in itertools.product(*(flat[k] for k in keys)):
            p = dict(zip(keys, combo))
            key = frozenset((k, _frozen(v)) for k, v in p.items())
            if key not in seen:  # a union may repeat a point (e.g. the default in each block)
                seen.add(key)
                points.append(p)
    return points


def _search(raw: Any, seeds: list[int] | None) -> tuple[SearchSpec, list[int]]:
    s = _check_mapping("search", raw)
    for k in s:
        if k not in SEARCH_KEYS:
            raise _err(f"search.{k}", s[k], "unknown key" + (_suggest(k, SEARCH_KEYS)
                                                              or "; allowed keys: " + ", ".join(SEARCH_KEYS)))
    algo = s.get("algorithm", "optuna")
    if algo != "optuna":
        raise _err("search.algorithm", algo, "allowed: optuna")
    metric = s.get("metric", M.TEST_SUCCESS)
    if metric not in METRIC_NAMES:
        raise _err("search.metric", metric, "allowed: a metric name of cher_sweep.metrics, e.g. "
                   f"{M.TEST_SUCCESS}" + (_suggest(str(metric), METRIC_NAMES) if isinstance(metric, str) else ""))
    mode = s.get("mode", "max")
    if mode not in ("max", "min"):
        raise _err("search.mode", mode, "allowed: max | min")
    num_samples = _int("search.num_samples", s.get("num_samples", 10), 1)
    if num_samples > MAX_TRIALS:
        raise _err("search.num_samples", num_samples, _TRIALS_ALLOWED)
    default_spt = len(seeds) if seeds else 1
    spt = _int("search.seeds_per_trial", s.get("seeds_per_trial", default_spt), 1)
    if seeds is None:
        seeds = list(range(spt))
    elif spt > len(seeds):
        raise _err("search.seeds_per_trial", spt, f"allowed: ≤ the number of seeds ({len(seeds)})")
    pruner = s.get("pruner", "asha")
    if pruner not in PRUNERS:
        raise _err("search.pruner", pruner, "allowed: " + " | ".join(PRUNERS))
    grace = _int("search.grace_period", s.get("grace_period", 1), 1)
    rf = _int("search.reduction_factor", s.get("reduction_factor", 2), 2)
    seed = _int("search.seed", s.get("seed", 0), 0)
    if seed > MAX_SEED:
        raise _err("search.seed", seed, "allowed: an integer in [0, 2**32 - 1]")
    mc = s.get("max_concurrent")
    max_concurrent = None if mc is None else _int("search.max_concurrent", mc, 1)
    searched = seeds[:spt]
    ho = s.get("heldout_seeds", [x for x in seeds if x not in searched])
    if not (isinstance(ho, list) and all(isinstance(x, int) and not isinstance(x, bool) and 0 <= x <= MAX_SEED
                                         for x in ho) and len(set(ho)) == len(ho) and len(ho) <= MAX_TRIALS):
        raise _err("search.heldout_seeds", ho, f"allowed: at most {MAX_TRIALS:,} distinct integers in [0, 2**32 - 1]")
    if set(ho) & set(searched):
        raise _err("search.heldout_seeds", ho, f"allowed: seeds the search does not train (it trains {searched})")
    space_raw = s.get("space")
    if not isinstance(space_raw, Mapping) or not space_raw:
        raise _err("search.space", space_raw, "allowed: a non-empty mapping of dotted keys to "
                   "{type: uniform|loguniform|int|choice, low, high | values}")
    space: dict[str, dict[str, Any]] = {}
    for k, dom in space_raw.items():
        key = f"search.space.{k}"
        if k in RESERVED:
            raise _err(key, dom, f"not a search key; use the spec's `{RESERVED[k]}`")
        dom = _check_mapping(key, dom, "{type: uniform|loguniform|int|choice, low, high | values}")
        t = dom.get("type")
        if t not in SPACE_TYPES:
            raise _err(f"{key}.type", t, "allowed: " + " | ".join(SPACE_TYPES))
        allowed_keys = ("type", "values") if t == "choice" else ("type", "low", "high")
        for dk in dom:
            if dk not in allowed_keys:
                raise _err(f"{key}.{dk}", dom[dk], f"unknown key for type {t}; allowed keys: " + ", ".join(allowed_keys))
        if t == "choice":
            vals = dom.get("values")
            if not isinstance(vals, list) or not vals:
                raise _err(f"{key}.values", vals, "allowed: a non-empty list")
            space[k] = {"type": t, "values": vals}
            continue
        if t == "int":
            lo, hi = (_int(f"{key}.{b}", dom.get(b), -(2**62)) for b in ("low", "high"))
            if hi > 2**62:
                raise _err(f"{key}.high", hi, "allowed: an integer ≤ 2**62")
            if lo > hi:
                raise _err(f"{key}.low", lo, f"allowed: low ≤ high (high = {hi})")
        else:
            lo, hi = (_number(f"{key}.{b}", dom.get(b)) for b in ("low", "high"))
            if not (math.isfinite(lo) and math.isfinite(hi)):
                raise _err(f"{key}.high", hi, "allowed: finite bounds")
            if lo >= hi:
                raise _err(f"{key}.low", lo, f"allowed: low < high (high = {hi})")
            if t == "loguniform" and lo <= 0:
                raise _err(f"{key}.low", lo, "allowed: low > 0 for loguniform")
        space[k] = {"type": t, "low": lo, "high": hi}
    return SearchSpec(algo, metric, mode, num_samples, space, spt, pruner, grace, rf, seed, max_concurrent,
                      tuple(ho)), seeds


def load_spec(path: str | Path, scale: str | None = None, sets: list[str] | None = None,
              seeds: int | list[int] | None = None) -> SweepSpec:
    """Read and validate a spec file; scale (--scale), sets (--set KEY=VALUE) and seeds (--seeds: a
    count or a list, in place of the file's `seeds`) override it.

    Raises ConfigError (file, dotted key, value, allowed) or SpecError, one line each.
    """
    path = Path(path)
    src = str(path)
    try:
        overrides = parse_sets(list(sets or []))
    except ConfigError as e:
        raise e.with_source("--set") from None
    raw = _read_yaml(path)
    if seeds is not None and isinstance(raw, dict):
        # The record (sweep.json's "spec") then shows the seeds that ran, not the file's.
        raw = {**raw, "seeds": seeds}
    try:
        return _load(raw, src, scale, overrides)
    except ConfigError as e:
        if seeds is not None and e.key == "seeds":
            raise ConfigError("--seeds", e.value, e.allowed, source="command line") from None
        raise (e if e.source else e.with_source(src)) from None


def _load(raw: Any, src: str, scale_arg: str | None, overrides: dict[str, Any]) -> SweepSpec:
    d = _check_mapping("<root>", raw, "a mapping with keys " + ", ".join(SPEC_KEYS))
    for k in d:
        if k not in SPEC_KEYS:
            raise _err(str(k), d[k], "unknown key" + (_suggest(str(k), SPEC_KEYS)
                                                       or "; allowed keys: " + ", ".join(SPEC_KEYS)))
    name = d.get("name")
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", name):
        raise _err("name", name, "allowed: a folder name of letters, digits, '_', '-', '.'")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise _err("description", description, "allowed: a string")
    scale = d.get("scale", "paper")
    if scale not in SCALES:
        raise _err("scale", scale, "allowed: " + " | ".join(SCALES))
    if scale_arg is not None:
        if scale_arg not in SCALES:
            raise ConfigError("--scale", scale_arg, "allowed: " + " | ".join(SCALES), source="command line")
        scale = scale_arg

    base_raw = d.get("base") or {}
    base = unflatten(_check_mapping("base", base_raw, "a mapping of training-config keys"))
    for k in RESERVED:
        if k in base:
            raise _err(f"base.{k}", base[k], f"not a base key; use the spec's `{RESERVED[k]}`")

    seeds_raw = d.get("seeds")
    seeds: list[int] | None
    if seeds_raw is None:
        seeds = None
    elif isinstance(seeds_raw, int) and not isinstance(seeds_raw, bool):
        if not 1 <= seeds_raw <= MAX_TRIALS:  # before range() builds the list
            raise _err("seeds", seeds_raw, _SEEDS_ALLOWED)
        seeds = list(range(seeds_raw))
    elif (isinstance(seeds_raw, list) and 0 < len(seeds_raw) <= MAX_TRIALS
          and all(isinstance(s, int) and not isinstance(s, bool) and 0 <= s <= MAX_SEED for s in seeds_raw)):
        if len(set(seeds_raw)) != len(seeds_raw):
            raise _err("seeds", seeds_raw, "allowed: distinct seeds")
        seeds = list(seeds_raw)
    else:
        raise _err("seeds", seeds_raw, _SEEDS_ALLOWED)

    res = _check_mapping("resources", d.get("resources") or {"cpu": 1})
    for k in res:
        if k not in ("cpu", "gpu"):
            raise _err(f"resources.{k}", res[k], "unknown key; allowed keys: cpu, gpu")
    resources = {"cpu": _number("resources.cpu", res.get("cpu", 1), 0, lo_open=True),
                 "gpu": _number("resources.gpu", res.get("gpu", 0), 0)}
    if resources["cpu"] > 1:
        # A learner runs on one torch thread and steps its envs in turn: a second CPU would sit idle.
        raise _err("resources.cpu", res["cpu"], "allowed: a number in (0, 1]: a trial uses one CPU "
                   "(parallelism comes from running trials at once)")
    stop = _check_mapping("stop", d.get("stop") or {}, "a mapping of result keys to thresholds")
    for k, v in stop.items():
        if k not in STOP_KEYS:
            raise _err(f"stop.{k}", v, "unknown result key" + (_suggest(str(k), STOP_KEYS) or
                       f"; allowed: a metric of cher_sweep.metrics (e.g. {M.TEST_SUCCESS}), seed_min/… or "
                       "seed_max/… of " + ", ".join(SPREAD_METRICS) + ", or Tune's " + ", ".join(TUNE_RESULT_KEYS)))
        _number(f"stop.{k}", v)
    max_failures = _int("max_failures", d.get("max_failures", 3), 0)
    checkpoint_every = _int("checkpoint_every", d.get("checkpoint_every", 1), 1)

    search = None
    if "search" in d:
        if d.get("grid"):
            raise _err("grid", d["grid"], "not allowed with search: Optuna cannot take a grid; "
                       "put fixed values in base and searched ones in search.space")
        search, seeds = _search(d["search"], seeds)
        points: list[dict[str, Any]] = [{}]
    else:
        points = _grid_points(d["grid"]) if "grid" in d else [{}]
        seeds = seeds if seeds is not None else [0]
        if len(points) * len(seeds) > MAX_TRIALS:  # before every point is validated
            raise _err("seeds" if len(points) == 1 else "grid", f"{len(points):,} grid points × {len(seeds):,} seeds",
                       _TRIALS_ALLOWED)

    # Every training config the sweep can build, validated before Ray starts.
    layers_common = [("", "--set", flatten(overrides))]
    envs_checked: set[str] = set()
    base_flat = flatten(base)
    cfg = None
    unique: dict[str, dict[str, Any]] = {}
    for p in points:
        try:
            cfg = _validate_train(train_dict(base, p, overrides, scale, 0), envs_checked)
        except ConfigError as e:
            raise _attribute(e, layers_common + [("grid.", None, p), ("base.", None, base_flat)], src) from None
        unique.setdefault(group_id(cfg), p)  # the first point of a training config stands for it
    merged = len(points) - len(unique)
    points = list(unique.values())
    warnings: list[str] = []
    if search is not None and search.seeds_per_trial < len(seeds):
        unused = seeds[search.seeds_per_trial:]
        warnings.append(f"warning: {src}: search.seeds_per_trial = {search.seeds_per_trial} trains seeds "
                        f"{seeds[:search.seeds_per_trial]}; seeds {unused} of `seeds` are not trained by the search"
                        + (" (they are the held-out seeds of its follow-up)" if set(unused) <= set(search.heldout_seeds)
                           else ""))
    if search is not None:
        for k, dom in search.space.items():
            ends = dom["values"] if dom["type"] == "choice" else [dom["low"], dom["high"]]
            names = [f"values[{i}]" for i in range(len(ends))] if dom["type"] == "choice" else ["low", "high"]
            for v, nm in zip(ends, names):
                try:
                    _validate_train(train_dict(base, {k: v}, overrides, scale, 0), envs_checked)
                except ConfigError as e:
                    if _matches(e.key, {k: v}):
                        raise ConfigError(f"search.space.{k}.{nm}", e.value, e.allowed, src) from None
                    raise _attribute(e, layers_common + [("base.", None, base_flat)], src) from None
    if resources["gpu"] == 0 and cfg is not None and cfg.device == "cuda":
        raise _err("resources.gpu", 0, "allowed: > 0 when the training device is cuda")
    return SweepSpec(name=name, description=description, scale=scale, base=base, points=points, seeds=seeds,
                     resources=resources, stop=stop, max_failures=max_failures, search=search,
                     checkpoint_every=checkpoint_every, overrides=overrides, spec_file=src, raw=dict(d),
                     merged=merged, warnings=tuple(warnings))


def heldout_spec(spec: SweepSpec, best: Mapping[str, Any]) -> dict[str, Any]:
    """The follow-up of a search, as a spec mapping (YAML-ready): the best suggestion (``best``: its
    searched keys) against the defaults (the base and --set values, else TrainConfig's), on the
    held-out seeds (search.heldout_seeds; else the 5 seeds after the spec's), so the winner is judged
    on seeds it was not chosen on."""
    s = spec.search
    if s is None:
        raise ValueError("heldout_spec: not a search spec")
    seeds = list(s.heldout_seeds) or [max(spec.seeds) + 1 + i for i in range(5)]
    default = flatten(spec.train_config({}, spec.seeds[0]).to_dict())
    plain = lambda v: v.item() if hasattr(v, "item") else v  # noqa: E731  (numpy scalars → YAML-safe)
    return {
        "name": f"{spec.name}_heldout",
        "description": f"Follow-up of {spec.spec_file or spec.name}: the search's best configuration against "
                       f"the defaults, on held-out seeds {seeds}.",
        "scale": spec.scale,
        "base": _deep_merge(dict(spec.base), spec.overrides),
        "grid": [{k: [plain(best[k])] for k in s.space}, {k: [default[k]] for k in s.space}],
        "seeds": seeds,
        "resources": dict(spec.resources),
        "max_failures": spec.max_failures,
        "checkpoint_every": spec.checkpoint_every,
    }
