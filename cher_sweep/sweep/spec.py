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

Everything is validated before Ray starts. The spec's sections are frozen dataclasses (SpecFile,
SearchSpec, Resources, the search domains) read by cher_sweep.config.from_mapping, TrainConfig's own
validator; every grid point and both ends of every search range go through TrainConfig.from_dict.
An error is one line naming the file, the dotted key, the bad value and what is allowed
(ConfigError / SpecError). Grid points that give the same training config (canonical_config:
another method's section dropped) are merged, the first kept.

cher_sweep.sweep.tuner turns a SweepSpec into a Tuner; cher_sweep.sweep.plan prices it (--dry-run).
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, Mapping

import yaml

from .. import metrics as M
from ..config import MAX_SEED, Scale, TrainConfig, group_id, train_dict
from ..schema import Allowed, ConfigError, coerce, from_mapping, suggest
from ..yamlutil import YAMLTooBig, deep_merge, flatten, load_yaml, unflatten
from ..yamlutil import parse_sets as config_parse_sets
from .seed_groups import SPREAD_METRICS


class SpecError(ValueError):
    """A spec problem that is not about one key (missing file, invalid YAML): one line."""


SpaceType = Literal["uniform", "loguniform", "int", "choice"]
Pruner = Literal["asha", "median", "none"]
SPACE_TYPES = SpaceType.__args__
PRUNERS = Pruner.__args__
SCALES = Scale.__args__
# Keys that belong to the sweep, not to a training config (set them with the spec's own keys).
RESERVED = {"seed": "seeds", "scale": "scale"}
METRIC_NAMES = tuple(v for k, v in vars(M).items() if k.isupper() and isinstance(v, str))
# What a trial reports besides the metrics: the seed spread (cher_sweep.sweep.seed_groups) and the counters
# Tune adds to every result (ray.tune.result's AUTO_RESULT_KEYS; tests/sweep/test_sweep_tuner.py checks this list).
SPREAD_NAMES = tuple(f"seed_{b}/{m}" for m in SPREAD_METRICS for b in ("min", "max"))
TUNE_RESULT_KEYS = ("training_iteration", "time_total_s", "time_this_iter_s", "time_since_restore",
                    "iterations_since_restore", "timesteps_total", "timesteps_since_restore", "episodes_total")
STOP_KEYS = METRIC_NAMES + SPREAD_NAMES + TUNE_RESULT_KEYS
# The most trials a spec may expand to (grid points × seeds, or a search's num_samples): generous
# (the paper's largest sweep is a few hundred), and small enough that listing them costs seconds.
MAX_TRIALS = 100_000
_TRIALS = f"at most {MAX_TRIALS:,} trials (cher_sweep.sweep.spec.MAX_TRIALS)"
_TRIALS_ALLOWED = f"allowed: {_TRIALS}"
_SEEDS = f"a list of integers ≥ 0 and ≤ 2**32 - 1, or a count ≥ 1 and ≤ {MAX_TRIALS:,}"
_DOMAIN = "{type: uniform|loguniform|int|choice, low, high | values}"
_GRID = "a mapping of dotted keys to non-empty lists"


# --------------------------------------------------------------------------------------
# the spec's sections as written, validated by cher_sweep.config.from_mapping
#
# A field's type says what the YAML may hold; Allowed says the rest, in the words of the error.
# A field whose default is None but whose type has no None is optional yet refuses an explicit null
# (from_mapping coerces only what is given): its value is derived below when it is not given.


def _at_least(lo: int) -> Allowed:
    return Allowed(f"an integer ≥ {lo}", ok=lambda v: v >= lo)


# A number as written: an int stays an int (a bound reads back as "high = 1", a stop threshold as 1).
Number = Annotated[int | float, Allowed("a number")]


def _seeds_in_range(v: int | tuple[int, ...]) -> bool:
    if isinstance(v, int):
        return 1 <= v <= MAX_TRIALS  # before range() builds the list
    return 0 < len(v) <= MAX_TRIALS and all(0 <= s <= MAX_SEED for s in v)


def _distinct(v: Any) -> bool:
    return not isinstance(v, tuple) or len(set(v)) == len(v)


# Rules with a predicate are named here, not written in a field's annotation: typing.get_type_hints
# evaluates a class's annotations with the class namespace as globals, where a lambda finds no module names.
Seeds = Annotated[int | tuple[int, ...], Allowed(_SEEDS, ok=_seeds_in_range), Allowed("distinct seeds", ok=_distinct)]
NumSamples = Annotated[int, _at_least(1), Allowed(_TRIALS, ok=lambda v: v <= MAX_TRIALS)]
SearchSeed = Annotated[int, _at_least(0), Allowed("an integer in [0, 2**32 - 1]", ok=lambda v: v <= MAX_SEED)]
_INT_BOUND = 2**62
IntHigh = Annotated[int, _at_least(-_INT_BOUND), Allowed("an integer ≤ 2**62", ok=lambda v: v <= _INT_BOUND)]
CpuShare = Annotated[Number, Allowed("a number > 0", ok=lambda v: v > 0),
                     Allowed("a number in (0, 1]: a trial uses one CPU (parallelism comes from running trials at once)",
                             ok=lambda v: v <= 1)]
GpuCount = Annotated[Number, Allowed("a number ≥ 0", ok=lambda v: v >= 0)]
HeldoutSeeds = Annotated[tuple[int, ...], Allowed(
    f"at most {MAX_TRIALS:,} distinct integers in [0, 2**32 - 1]",
    ok=lambda v: all(0 <= x <= MAX_SEED for x in v) and _distinct(v) and len(v) <= MAX_TRIALS)]


@dataclass(frozen=True, kw_only=True)
class SearchSpec:
    """The spec's ``search`` block: Optuna TPE over seed groups (docs/sweeps.md).

    Read as written by from_mapping; _resolve_search then fills in seeds_per_trial (default: all the
    spec's seeds) and heldout_seeds (default: the seeds the search leaves out) and checks ``space``,
    which it leaves as {dotted key: {type, low, high} or {type, values}}.
    """

    MAPPING_ALLOWED: ClassVar[str] = "a mapping"

    algorithm: Literal["optuna"] = "optuna"
    metric: Annotated[str, Allowed(f"a metric name of cher_sweep.metrics, e.g. {M.TEST_SUCCESS}",
                                   among=METRIC_NAMES)] = M.TEST_SUCCESS
    mode: Literal["max", "min"] = "max"
    num_samples: NumSamples = 10
    space: Annotated[Mapping[str, Any], Allowed(f"a non-empty mapping of dotted keys to {_DOMAIN}", ok=bool)]
    seeds_per_trial: Annotated[int, _at_least(1)] = None  # type: ignore[assignment]
    pruner: Pruner = "asha"
    grace_period: Annotated[int, _at_least(1)] = 1
    reduction_factor: Annotated[int, _at_least(2)] = 2
    seed: SearchSeed = 0
    max_concurrent: Annotated[int, _at_least(1)] | None = None  # suggestions trained at once (None: what the CPUs allow)
    heldout_seeds: HeldoutSeeds = None  # type: ignore[assignment]  # the follow-up's seeds: best configuration vs the defaults


@dataclass(frozen=True)
class _Choice:
    type: Literal["choice"]
    values: Annotated[list[Any], Allowed("a non-empty list", ok=bool)]

    def _check(self, p: str) -> None:  # a choice has no rule across its keys
        pass


@dataclass(frozen=True)
class _IntRange:
    type: Literal["int"]
    low: Annotated[int, _at_least(-_INT_BOUND)]
    high: IntHigh

    def _check(self, p: str) -> None:
        if self.low > self.high:
            raise ConfigError(f"{p}low", self.low, f"allowed: low ≤ high (high = {self.high})")


@dataclass(frozen=True)
class _RealRange:
    type: Literal["uniform", "loguniform"]
    low: Number
    high: Number

    def _check(self, p: str) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high)):
            raise ConfigError(f"{p}high", self.high, "allowed: finite bounds")
        if self.low >= self.high:
            raise ConfigError(f"{p}low", self.low, f"allowed: low < high (high = {self.high})")
        if self.type == "loguniform" and self.low <= 0:
            raise ConfigError(f"{p}low", self.low, "allowed: low > 0 for loguniform")


DOMAINS = {"choice": _Choice, "int": _IntRange, "uniform": _RealRange, "loguniform": _RealRange}


@dataclass(frozen=True)
class Resources:
    """Per trial. A learner runs on one torch thread and steps its envs in turn: a second CPU would sit idle."""

    MAPPING_ALLOWED: ClassVar[str] = "a mapping"

    cpu: CpuShare = 1
    gpu: GpuCount = 0


def _is_folder_name(s: str) -> bool:
    return re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", s) is not None


@dataclass(frozen=True, kw_only=True)
class SpecFile:
    """A spec file's top-level keys as written (the module docstring shows one); _load makes a SweepSpec of it."""

    MAPPING_ALLOWED: ClassVar[str] = "a mapping with keys {keys}"

    name: Annotated[str, Allowed("a folder name of letters, digits, '_', '-', '.'", ok=_is_folder_name)]
    description: str = ""
    scale: Scale = "paper"
    base: Annotated[Mapping[str, Any], Allowed("a mapping of training-config keys")] = field(default_factory=dict)
    grid: Any = None  # _grid_points reads it from the mapping as written, where `grid: null` is a mistake
    seeds: Seeds | None = None
    resources: Resources = field(default_factory=Resources)
    stop: Annotated[Mapping[str, Number], Allowed("a mapping of result keys to thresholds")] = field(default_factory=dict)
    max_failures: Annotated[int, _at_least(0)] = 3
    checkpoint_every: Annotated[int, _at_least(1)] = 1
    search: SearchSpec = None  # type: ignore[assignment]  # None: a grid sweep (an explicit null is refused)


SPEC_KEYS = tuple(f.name for f in dataclasses.fields(SpecFile))
SEARCH_KEYS = tuple(f.name for f in dataclasses.fields(SearchSpec))
# `base:`, `resources:` and `stop:` left empty (null, or an empty list) read as not given.
_EMPTY_IS_UNSET = ("base", "resources", "stop")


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
        raise _err("grid", grid, f"allowed: {_GRID}, or a list of such mappings (omit grid for a single configuration)")
    points: list[dict[str, Any]] = []
    seen: set[frozenset] = set()
    total = 0
    for i, block in enumerate(blocks):
        where = f"grid[{i}]" if isinstance(grid, list) else "grid"
        block = coerce(where, block, Annotated[Mapping[str, Any], Allowed(_GRID)])
        if not block:
            raise _err(where, block, f"allowed: {_GRID} (omit grid for a single configuration)")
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


def _space(written: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """search.space → {dotted key: {type, low, high} or {type, values}}, each domain checked."""
    space: dict[str, dict[str, Any]] = {}
    for k, dom in written.items():
        key = f"search.space.{k}"
        if k in RESERVED:
            raise _err(key, dom, f"not a search key; use the spec's `{RESERVED[k]}`")
        dom = coerce(key, dom, Annotated[Mapping[str, Any], Allowed(_DOMAIN)])
        t = coerce(f"{key}.type", dom.get("type"), SpaceType)
        d = from_mapping(DOMAINS[t], dom, key + ".")
        d._check(key + ".")
        space[k] = dataclasses.asdict(d)
    return space


def _resolve_search(s: SearchSpec, seeds: list[int] | None) -> tuple[SearchSpec, list[int]]:
    """Fill in what the search block leaves to the spec's seeds; returns it with the seeds to use
    (without a `seeds` key: the first seeds_per_trial)."""
    spt = s.seeds_per_trial if s.seeds_per_trial is not None else (len(seeds) if seeds else 1)
    if seeds is None:
        seeds = list(range(spt))
    elif spt > len(seeds):
        raise _err("search.seeds_per_trial", spt, f"allowed: ≤ the number of seeds ({len(seeds)})")
    searched = seeds[:spt]
    ho = s.heldout_seeds if s.heldout_seeds is not None else tuple(x for x in seeds if x not in searched)
    if set(ho) & set(searched):
        raise _err("search.heldout_seeds", list(ho), f"allowed: seeds the search does not train (it trains {searched})")
    return replace(s, seeds_per_trial=spt, heldout_seeds=tuple(ho), space=_space(s.space)), seeds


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


def _read_sections(raw: Any) -> SpecFile:
    if isinstance(raw, Mapping):
        raw = {k: v for k, v in raw.items() if v or k not in _EMPTY_IS_UNSET}
    return from_mapping(SpecFile, raw)


def _scale(written: str, scale_arg: str | None) -> str:
    """The spec's scale, or --scale's."""
    if scale_arg is None:
        return written
    try:
        return coerce("--scale", scale_arg, Scale)
    except ConfigError as e:
        raise e.with_source("command line") from None


def _base(written: Mapping[str, Any]) -> dict[str, Any]:
    base = unflatten(written)
    for k in RESERVED:
        if k in base:
            raise _err(f"base.{k}", base[k], f"not a base key; use the spec's `{RESERVED[k]}`")
    return base


def _seed_list(written: int | tuple[int, ...] | None) -> list[int] | None:
    """`seeds`: a count n (seeds 0..n-1) or the seeds themselves; None when not given."""
    if written is None:
        return None
    return list(range(written)) if isinstance(written, int) else list(written)


def _stop(written: Mapping[str, Any]) -> dict[str, Any]:
    for k, v in written.items():
        if k not in STOP_KEYS:
            raise _err(f"stop.{k}", v, "unknown result key" + (suggest(str(k), STOP_KEYS) or
                       f"; allowed: a metric of cher_sweep.metrics (e.g. {M.TEST_SUCCESS}), seed_min/… or "
                       "seed_max/… of " + ", ".join(SPREAD_METRICS) + ", or Tune's " + ", ".join(TUNE_RESULT_KEYS)))
    return dict(written)


def _points(d: Mapping[str, Any], seeds: list[int]) -> list[dict[str, Any]]:
    """The grid's points ([{}] without a grid), their count with the seeds' checked before any is validated."""
    points = _grid_points(d["grid"]) if "grid" in d else [{}]
    if len(points) * len(seeds) > MAX_TRIALS:
        raise _err("seeds" if len(points) == 1 else "grid", f"{len(points):,} grid points × {len(seeds):,} seeds",
                   _TRIALS_ALLOWED)
    return points


def _unique_points(points: list[dict[str, Any]], base: dict[str, Any], overrides: dict[str, Any], scale: str,
                   src: str, envs_checked: set[str]) -> tuple[list[dict[str, Any]], TrainConfig | None]:
    """Every grid point's training config, validated; the points that give distinct ones (the first of
    each kept), and the last config (to check resources against)."""
    set_flat, base_flat = flatten(overrides), flatten(base)
    cfg = None
    unique: dict[str, dict[str, Any]] = {}
    for p in points:
        try:
            cfg = _validate_train(train_dict(base, p, overrides, scale, 0), envs_checked)
        except ConfigError as e:
            raise _attribute(e, [("", "--set", set_flat), ("grid.", None, p), ("base.", None, base_flat)], src) from None
        unique.setdefault(group_id(cfg), p)  # the first point of a training config stands for it
    return list(unique.values()), cfg


def _check_search_ends(search: SearchSpec, base: dict[str, Any], overrides: dict[str, Any], scale: str, src: str,
                       envs_checked: set[str]) -> None:
    """Both ends of every searched range (every value of a choice) make a valid training config."""
    layers = [("", "--set", flatten(overrides)), ("base.", None, flatten(base))]
    for k, dom in search.space.items():
        ends = dom["values"] if dom["type"] == "choice" else [dom["low"], dom["high"]]
        names = [f"values[{i}]" for i in range(len(ends))] if dom["type"] == "choice" else ["low", "high"]
        for v, nm in zip(ends, names):
            try:
                _validate_train(train_dict(base, {k: v}, overrides, scale, 0), envs_checked)
            except ConfigError as e:
                if _matches(e.key, {k: v}):
                    raise ConfigError(f"search.space.{k}.{nm}", e.value, e.allowed, src) from None
                raise _attribute(e, layers, src) from None


def _search_warnings(search: SearchSpec | None, seeds: list[int], src: str) -> list[str]:
    if search is None or search.seeds_per_trial >= len(seeds):
        return []
    unused = seeds[search.seeds_per_trial:]
    return [f"warning: {src}: search.seeds_per_trial = {search.seeds_per_trial} trains seeds "
            f"{seeds[:search.seeds_per_trial]}; seeds {unused} of `seeds` are not trained by the search"
            + (" (they are the held-out seeds of its follow-up)" if set(unused) <= set(search.heldout_seeds) else "")]


def _load(raw: Any, src: str, scale_arg: str | None, overrides: dict[str, Any]) -> SweepSpec:
    f = _read_sections(raw)
    d = dict(raw)
    scale = _scale(f.scale, scale_arg)
    base = _base(f.base)
    seeds = _seed_list(f.seeds)
    stop = _stop(f.stop)
    search = f.search
    if search is not None:
        if d.get("grid"):
            raise _err("grid", d["grid"], "not allowed with search: Optuna cannot take a grid; "
                       "put fixed values in base and searched ones in search.space")
        search, seeds = _resolve_search(search, seeds)
        points: list[dict[str, Any]] = [{}]
    else:
        seeds = seeds if seeds is not None else [0]
        points = _points(d, seeds)

    # Every training config the sweep can build, validated before Ray starts.
    envs_checked: set[str] = set()
    unique, cfg = _unique_points(points, base, overrides, scale, src, envs_checked)
    if search is not None:
        _check_search_ends(search, base, overrides, scale, src, envs_checked)
    resources = {"cpu": f.resources.cpu, "gpu": f.resources.gpu}
    if resources["gpu"] == 0 and cfg is not None and cfg.device == "cuda":
        raise _err("resources.gpu", 0, "allowed: > 0 when the training device is cuda")
    return SweepSpec(name=f.name, description=f.description, scale=scale, base=base, points=unique, seeds=seeds,
                     resources=resources, stop=stop, max_failures=f.max_failures, search=search,
                     checkpoint_every=f.checkpoint_every, overrides=overrides, spec_file=src, raw=d,
                     merged=len(points) - len(unique), warnings=tuple(_search_warnings(search, seeds, src)))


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
        "base": deep_merge(dict(spec.base), spec.overrides),
        "grid": [{k: [plain(best[k])] for k in s.space}, {k: [default[k]] for k in s.space}],
        "seeds": seeds,
        "resources": dict(spec.resources),
        "max_failures": spec.max_failures,
        "checkpoint_every": spec.checkpoint_every,
    }
