"""Sweep specs: YAML → validated SweepSpec → ray.tune.Tuner.

A spec (README "Sweeps"; one per experiment in search_spaces/):

    name: lambda0                      # folder under the storage: <storage>/<name>/
    description: Fig. 4 ...
    scale: laptop                      # paper | laptop | smoke (budget preset; --scale overrides)
    base: {method: cher, epochs: 10}   # training-config overrides, nested or dotted keys
    grid:                              # dotted keys → lists; the cross product
      env: [HandReach-v3, HandManipulatePenRotate-v1]
      cher.lambda0: [0, 0.1, 1]
    # or a list of such mappings: the union of their cross products (one switch at a time)
    seeds: [0, 1, 2, 3, 4]             # or a count: 5 → 0..4
    resources: {cpu: 1, gpu: 0}        # per trial
    stop: {time_total_s: 3600}         # Tune stop criteria (result key → threshold)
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
      space:
        cher.lambda0: {type: loguniform, low: 0.01, high: 10}
        cher.eta: {type: choice, values: [0, 1e-4, 1e-3]}

Everything is validated before Ray starts: every grid point and both ends of every search
range go through TrainConfig.from_dict. An error is one line naming the file, the dotted
key, the bad value and what is allowed (ConfigError / SpecError).

Only the Tuner-building functions import Ray (lazily), so validation and --dry-run stay fast.
"""

from __future__ import annotations

import difflib
import itertools
import json
import math
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping

import yaml

from . import metrics as M
from .config import ConfigError, TrainConfig, _deep_merge, flatten, unflatten


class SpecError(ValueError):
    """A spec problem that is not about one key (missing file, invalid YAML): one line."""


SPEC_KEYS = ("name", "description", "scale", "base", "grid", "seeds", "resources", "stop", "max_failures",
             "checkpoint_every", "search")
SEARCH_KEYS = ("algorithm", "metric", "mode", "num_samples", "space", "seeds_per_trial", "pruner", "grace_period",
               "reduction_factor", "seed")
SPACE_TYPES = ("uniform", "loguniform", "int", "choice")
PRUNERS = ("asha", "median", "none")
SCALES = ("paper", "laptop", "smoke")
# Keys that belong to the sweep, not to a training config (set them with the spec's own keys).
RESERVED = {"seed": "seeds", "scale": "scale"}
METRIC_NAMES = tuple(v for k, v in vars(M).items() if k.isupper() and isinstance(v, str))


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


def train_dict(base: Mapping, point: Mapping, overrides: Mapping, scale: str, seed: int) -> dict[str, Any]:
    """The training-config dict of one run: base ← grid point (dotted keys) ← --set overrides, + scale, seed."""
    d = _deep_merge(dict(base), unflatten(dict(point)))
    d = _deep_merge(d, overrides)
    d["scale"], d["seed"] = scale, int(seed)
    return d


# --------------------------------------------------------------------------------------
# loading and validation


def _suggest(word: str, options) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def _err(key: str, value: Any, allowed: str) -> ConfigError:
    return ConfigError(key, value, allowed)


def parse_sets(sets: list[str]) -> dict[str, Any]:
    """['cher.lambda0=0.5', 'epochs=3'] → nested dict; values parsed as YAML."""
    flat: dict[str, Any] = {}
    for kv in sets:
        if "=" not in kv:
            raise ConfigError(kv, kv, "expected KEY=VALUE", source="--set")
        k, v = kv.split("=", 1)
        k = k.strip()
        try:
            flat[k] = yaml.safe_load(v)
        except yaml.YAMLError:
            raise ConfigError(k, v, "the value must parse as YAML", source="--set") from None
        if k in RESERVED:
            raise ConfigError(k, flat[k], f"not a --set key; use the spec's `{RESERVED[k]}` "
                              + ("or --scale" if k == "scale" else "list"), source="--set")
    return unflatten(flat)


def _read_yaml(path: Path) -> Any:
    if not path.is_file():
        raise SpecError(f"{path}: no such file")
    try:
        return yaml.safe_load(path.read_text())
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
    from .envs import check_env_id  # noqa: PLC0415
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


def _grid_points(grid: Any) -> list[dict[str, Any]]:
    blocks = grid if isinstance(grid, list) else [grid]
    if isinstance(grid, list) and not grid:
        raise _err("grid", grid, "allowed: a mapping of dotted keys to non-empty lists, or a list of such "
                   "mappings (omit grid for a single configuration)")
    points: list[dict[str, Any]] = []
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
        for combo in itertools.product(*(flat[k] for k in keys)):
            p = dict(zip(keys, combo))
            if p not in points:  # a union may repeat a point (e.g. the default in each block)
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
    return SearchSpec(algo, metric, mode, num_samples, space, spt, pruner, grace, rf, seed), seeds


def load_spec(path: str | Path, scale: str | None = None, sets: list[str] | None = None) -> SweepSpec:
    """Read and validate a spec file; scale (--scale) and sets (--set KEY=VALUE) override it.

    Raises ConfigError (file, dotted key, value, allowed) or SpecError, one line each.
    """
    path = Path(path)
    src = str(path)
    try:
        overrides = parse_sets(list(sets or []))
    except ConfigError as e:
        raise e.with_source("--set") from None
    raw = _read_yaml(path)
    try:
        return _load(raw, src, scale, overrides)
    except ConfigError as e:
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
        if seeds_raw < 1:
            raise _err("seeds", seeds_raw, "allowed: a list of integers ≥ 0, or a count ≥ 1")
        seeds = list(range(seeds_raw))
    elif (isinstance(seeds_raw, list) and seeds_raw
          and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds_raw)):
        if len(set(seeds_raw)) != len(seeds_raw):
            raise _err("seeds", seeds_raw, "allowed: distinct seeds")
        seeds = list(seeds_raw)
    else:
        raise _err("seeds", seeds_raw, "allowed: a list of integers ≥ 0, or a count ≥ 1")

    res = _check_mapping("resources", d.get("resources") or {"cpu": 1})
    for k in res:
        if k not in ("cpu", "gpu"):
            raise _err(f"resources.{k}", res[k], "unknown key; allowed keys: cpu, gpu")
    resources = {"cpu": _number("resources.cpu", res.get("cpu", 1), 0, lo_open=True),
                 "gpu": _number("resources.gpu", res.get("gpu", 0), 0)}
    stop = _check_mapping("stop", d.get("stop") or {}, "a mapping of result keys to thresholds")
    for k, v in stop.items():
        if not isinstance(k, str):
            raise _err("stop", k, "allowed: result-key names")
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

    # Every training config the sweep can build, validated before Ray starts.
    layers_common = [("", "--set", flatten(overrides))]
    envs_checked: set[str] = set()
    base_flat = flatten(base)
    cfg = None
    for p in points:
        try:
            cfg = _validate_train(train_dict(base, p, overrides, scale, 0), envs_checked)
        except ConfigError as e:
            raise _attribute(e, layers_common + [("grid.", None, p), ("base.", None, base_flat)], src) from None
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
                     checkpoint_every=checkpoint_every, overrides=overrides, spec_file=src, raw=dict(d))


# --------------------------------------------------------------------------------------
# storage


def resolve_storage(storage: str | None) -> str:
    """A local path (made absolute; Tune requires it) or a URI Tune accepts (s3://, gs://, file://)."""
    storage = storage or "results"
    if "://" in storage:
        return storage.rstrip("/")
    return str(Path(storage).expanduser().resolve())


def experiment_path(storage: str, name: str) -> str:
    return f"{storage}/{name}"


def _fs(uri_or_path: str):
    """(pyarrow filesystem, path) for a local path or a storage URI."""
    import pyarrow.fs  # noqa: PLC0415  (a Ray Tune dependency)
    if "://" not in uri_or_path:
        return pyarrow.fs.LocalFileSystem(), uri_or_path
    return pyarrow.fs.FileSystem.from_uri(uri_or_path)


def write_text(uri_or_path: str, text: str) -> None:
    fs, path = _fs(uri_or_path)
    fs.create_dir(path.rsplit("/", 1)[0], recursive=True)
    with fs.open_output_stream(path) as f:
        f.write(text.encode())


def exists(uri_or_path: str) -> bool:
    import pyarrow.fs  # noqa: PLC0415
    fs, path = _fs(uri_or_path)
    return fs.get_file_info(path).type != pyarrow.fs.FileType.NotFound


def remove_tree(uri_or_path: str) -> None:
    fs, path = _fs(uri_or_path)
    fs.delete_dir(path)


def _git_commit() -> str:
    import subprocess  # noqa: PLC0415
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(__file__).parent, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() if out.returncode == 0 else ""
    except (OSError, subprocess.SubprocessError):
        return ""


def sweep_record(spec: SweepSpec) -> dict[str, Any]:
    """The content of <storage>/<name>/sweep.json (the analysis contract)."""
    from .trainable import versions  # noqa: PLC0415
    return {"name": spec.name, "description": spec.description, "scale": spec.scale, "spec_file": spec.spec_file,
            "spec": spec.raw, "overrides": spec.overrides, "versions": versions(), "git_commit": _git_commit(),
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def write_sweep_json(spec: SweepSpec, storage: str) -> str:
    path = experiment_path(storage, spec.name) + "/sweep.json"
    write_text(path, json.dumps(sweep_record(spec), indent=2, default=str) + "\n")
    return path


# --------------------------------------------------------------------------------------
# the Tuner


def _domain(dom: Mapping[str, Any]):
    from ray import tune  # noqa: PLC0415
    t = dom["type"]
    if t == "uniform":
        return tune.uniform(dom["low"], dom["high"])
    if t == "loguniform":
        return tune.loguniform(dom["low"], dom["high"])
    if t == "int":
        return tune.randint(dom["low"], dom["high"] + 1)  # high is inclusive in the spec
    return tune.choice(dom["values"])


def param_space(spec: SweepSpec, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Tune's param_space; see cher_sweep.trainable for the keys."""
    from ray import tune  # noqa: PLC0415
    ps: dict[str, Any] = {"sweep": spec.name, "scale": spec.scale, "base": spec.base, "overrides": spec.overrides,
                          "checkpoint_every": spec.checkpoint_every}
    if spec.search is None:
        ps["point"] = tune.grid_search(spec.points)
        ps["seed"] = tune.grid_search(spec.seeds)
    else:
        ps["point"] = {k: _domain(d) for k, d in spec.search.space.items()}
        ps["seeds"] = spec.trial_seed_groups[0]
    ps.update(extra or {})
    return ps


def _trainable(spec: SweepSpec):
    from ray import tune  # noqa: PLC0415

    from .trainable import train_trial  # noqa: PLC0415
    return tune.with_resources(train_trial, {"cpu": spec.resources["cpu"], "gpu": spec.resources["gpu"]})


def search_components(spec: SweepSpec) -> dict[str, Any]:
    """metric, mode, num_samples, search_alg and scheduler of the sweep's TuneConfig.

    Grid: every point × seed once, FIFO. Search: OptunaSearch (TPE, seeded) over seed groups;
    ASHA or the median stopping rule prune on the reported metric, which is the seed median."""
    out: dict[str, Any] = {"metric": M.TEST_SUCCESS, "mode": "max", "num_samples": 1, "search_alg": None,
                           "scheduler": None}
    s = spec.search
    if s is None:
        return out
    import optuna  # noqa: PLC0415
    from ray.tune.search.optuna import OptunaSearch  # noqa: PLC0415
    epochs = spec.train_config(spec.points[0], 0).epochs
    out.update(metric=s.metric, mode=s.mode, num_samples=s.num_samples,
               search_alg=OptunaSearch(sampler=optuna.samplers.TPESampler(seed=s.seed)))
    if s.pruner == "asha":
        from ray.tune.schedulers import ASHAScheduler  # noqa: PLC0415
        out["scheduler"] = ASHAScheduler(time_attr="training_iteration", max_t=epochs,
                                         grace_period=min(s.grace_period, epochs), reduction_factor=s.reduction_factor)
    elif s.pruner == "median":
        from ray.tune.schedulers import MedianStoppingRule  # noqa: PLC0415
        out["scheduler"] = MedianStoppingRule(time_attr="training_iteration", grace_period=s.grace_period,
                                              min_samples_required=3)
    return out


def build_tuner(spec: SweepSpec, storage: str, max_concurrent: int | None = None,
                extra_config: Mapping[str, Any] | None = None, verbose: int | None = None):
    """The Tuner of a sweep (see search_components); results under <storage>/<spec.name>/."""
    from ray import tune  # noqa: PLC0415

    from . import trainable as T  # noqa: PLC0415
    tune_config = tune.TuneConfig(**search_components(spec), max_concurrent_trials=max_concurrent,
                                  trial_dirname_creator=T.trial_dirname)
    run_config = tune.RunConfig(
        name=spec.name, storage_path=storage, stop=spec.stop or None,
        failure_config=tune.FailureConfig(max_failures=spec.max_failures),
        checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
        # Trial artifacts (curves.csv, provenance.json, snapshots) live in the trial's working
        # directory and reach storage on every checkpoint, from any node.
        sync_config=tune.SyncConfig(sync_artifacts=True),
        callbacks=[T.ResumableCSVLogger(), T.ResumableJsonLogger()],
        verbose=verbose,
    )
    return tune.Tuner(_trainable(spec), param_space=param_space(spec, extra_config), tune_config=tune_config,
                      run_config=run_config)


def restore_tuner(spec: SweepSpec, storage: str):
    """Continue <storage>/<name>: finished trials stay, unfinished ones continue from their last
    checkpoint, errored ones are retried from theirs."""
    from ray import tune  # noqa: PLC0415
    return tune.Tuner.restore(experiment_path(storage, spec.name), trainable=_trainable(spec),
                              resume_unfinished=True, resume_errored=True, restart_errored=False)


def can_restore(storage: str, name: str) -> bool:
    from ray import tune  # noqa: PLC0415
    return tune.Tuner.can_restore(experiment_path(storage, name))


# --------------------------------------------------------------------------------------
# the closing table


def summary(results, metric: str = M.TEST_SUCCESS) -> str:
    """Final-epoch `metric` per configuration: median and IQR over seeds (grid) or the seed-group
    median and range (search), one row per configuration, best first."""
    import numpy as np  # noqa: PLC0415
    groups: dict[str, dict[str, Any]] = {}
    errored = 0
    for r in results:
        m = r.metrics or {}
        if r.error is not None:
            errored += 1
        if metric not in m:
            continue
        point = (r.config or {}).get("point", {})
        label = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in point.items()) or "base"
        g = groups.setdefault(m.get("group_id", label), {"label": label, "vals": [], "lo": [], "hi": [],
                                                         "epoch": m.get(M.EPOCH), "n_seeds": 0})
        g["vals"].append(float(m[metric]))
        g["lo"].append(float(m.get(f"seed_min/{metric}", m[metric])))
        g["hi"].append(float(m.get(f"seed_max/{metric}", m[metric])))
        g["n_seeds"] += int(m.get("n_seeds", 1))
    if not groups:
        return f"(no results with {metric})"
    rows = []
    for g in groups.values():
        v = np.asarray(g["vals"])
        if len(v) > 1:
            spread = f"IQR {np.percentile(v, 25):.3f}–{np.percentile(v, 75):.3f}"
        else:
            spread = f"seeds {min(g['lo']):.3f}–{max(g['hi']):.3f}" if g["n_seeds"] > 1 else ""
        rows.append((float(np.median(v)), g["label"], g["n_seeds"], g["epoch"], spread))
    rows.sort(key=lambda r: -r[0])
    w = max(len("configuration"), *(len(r[1]) for r in rows))
    out = [f"{'configuration':{w}s}  seeds  epoch  median {metric}  spread",
           *(f"{lab:{w}s}  {n:5d}  {str(ep):>5s}  {med:.3f}{'':{len(metric) + 2}s}{spread}"
             for med, lab, n, ep, spread in rows)]
    if errored:
        out.append(f"({errored} trial(s) ended in an error; see their error.txt)")
    return "\n".join(out)


# --------------------------------------------------------------------------------------
# --dry-run: budgets and a core-hours estimate from rates measured on this machine

# An allowance for the loop's cost beyond env steps, policy calls, updates and CHER selection
# (storing, sampling, normaliser, Python). Checked once here: a laptop-scale FetchReach HER
# epoch measured 3.9 s; the estimate from rates measured at a load average of ~2 gave 4.7 s.
LOOP_OVERHEAD = 1.15


@dataclass(frozen=True)
class TrialBudget:
    point: dict[str, Any]
    seeds: list[int]
    env: str
    method: str
    workers: int
    epochs: int
    env_steps: int        # training env steps, all seeds of the trial
    test_env_steps: int
    grad_steps: int       # gradient steps, all seeds of the trial
    seconds: float        # estimated wall seconds on one core


class _Rates:
    """Per-call times measured here, cached by shape: env step, policy call, update, selection."""

    def __init__(self):
        self.step: dict[str, float] = {}
        self.act: dict[tuple, float] = {}
        self.upd: dict[tuple, float] = {}
        self.sel: dict[tuple, float | None] = {}
        self.notes: list[str] = []

    @staticmethod
    def _time(fn, n: int, warm: int = 2) -> float:
        for _ in range(warm):
            fn()
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        return (time.perf_counter() - t0) / n

    def measure(self, cfg: TrainConfig) -> tuple[float, float, float, float]:
        import numpy as np  # noqa: PLC0415
        import torch  # noqa: PLC0415

        from .ddpg import DDPG  # noqa: PLC0415
        from .envs import env_spec, make_env  # noqa: PLC0415
        torch.set_num_threads(1)
        env_id = cfg.env
        if env_id not in self.step:
            env = make_env(env_id)
            sp = env_spec(env_id, env)
            rng = np.random.default_rng(0)
            env.reset(seed=0)
            for _ in range(10):  # warm-up
                env.step(rng.uniform(-1, 1, sp.act_dim).astype(np.float32))
            n = 3 * sp.T
            t0 = time.perf_counter()
            for i in range(n):
                if i % sp.T == 0:
                    env.reset()
                env.step(rng.uniform(-1, 1, sp.act_dim).astype(np.float32))
            self.step[env_id] = (time.perf_counter() - t0) / n
            self._spec = getattr(self, "_spec", {})
            self._spec[env_id] = sp
        sp = self._spec[env_id]
        B = cfg.batch_size * cfg.workers
        key = (sp.obs_dim, sp.goal_dim, sp.act_dim, cfg.ddpg.hidden, cfg.ddpg.layers)
        if (key, cfg.n_envs) not in self.act or (key, B) not in self.upd:
            agent = DDPG(sp.obs_dim, sp.goal_dim, sp.act_dim, cfg.ddpg, 0.98, torch.Generator().manual_seed(0))
            rng = np.random.default_rng(0)
            o = rng.standard_normal((cfg.n_envs, sp.obs_dim)).astype(np.float32)
            g = rng.standard_normal((cfg.n_envs, sp.goal_dim)).astype(np.float32)
            self.act[(key, cfg.n_envs)] = self._time(lambda: agent.act(o, g), 50, warm=5)
            batch = {"o": rng.standard_normal((B, sp.obs_dim)).astype(np.float32),
                     "o2": rng.standard_normal((B, sp.obs_dim)).astype(np.float32),
                     "g": rng.standard_normal((B, sp.goal_dim)).astype(np.float32),
                     "u": rng.uniform(-1, 1, (B, sp.act_dim)).astype(np.float32),
                     "r": -rng.integers(0, 2, B).astype(np.float32)}
            self.upd[(key, B)] = self._time(lambda: agent.update(batch), 15, warm=5)
        skey = (cfg.method, env_id, cfg.workers, json.dumps(cfg.cher.__dict__, sort_keys=True, default=str))
        if skey not in self.sel:
            self.sel[skey] = self._selection(cfg, sp)
        return self.step[env_id], self.act[(key, cfg.n_envs)], self.upd[(key, B)], self.sel[skey] or 0.0

    def _selection(self, cfg: TrainConfig, sp) -> float | None:
        """Seconds per CHER selection call (all workers) on random candidates; 0 for the others."""
        if cfg.method != "cher":
            return 0.0
        import numpy as np  # noqa: PLC0415

        from .selection import Candidates, make_selector  # noqa: PLC0415
        try:
            sel = make_selector(cfg, sp.T)
        except (NotImplementedError, ImportError) as e:
            self.notes.append(f"CHER selection time not included ({e})")
            return None
        rng = np.random.default_rng(0)
        W, C, dg = cfg.workers, cfg.cher.candidates, sp.goal_dim
        a = lambda: rng.standard_normal((W, C, dg))  # noqa: E731
        cands = Candidates(g=a(), ag=a(), ag_next=a(), desired=a(), relabelled=rng.random((W, C)) < 0.8,
                           episode=np.zeros((W, C), int), t=np.zeros((W, C), int))
        return self._time(lambda: sel.select(cands, rng), 5, warm=1)


def budget(cfg: TrainConfig, T: int) -> tuple[int, int, int]:
    """(training env steps, test env steps, gradient steps) of one run."""
    per_batch = cfg.n_envs * T
    return cfg.epochs * cfg.cycles * per_batch, cfg.epochs * cfg.test_rollouts * per_batch, cfg.epochs * cfg.cycles * cfg.batches


def plan(spec: SweepSpec, measure: bool = True) -> tuple[list[TrialBudget], list[str]]:
    """Every trial's budget and estimated single-core seconds. Search mode: num_samples trials at
    the base budget (an upper bound: pruning stops some early)."""
    from .envs import env_spec  # noqa: PLC0415
    rates = _Rates()
    out: list[TrialBudget] = []
    for point, seeds in spec.trials():
        cfg = spec.train_config(point, seeds[0])
        if measure:
            t_step, t_act, t_upd, t_sel = rates.measure(cfg)
            T = rates._spec[cfg.env].T
        else:
            T = env_spec(cfg.env).T
        steps, test_steps, grads = budget(cfg, T)
        seconds = 0.0
        if measure:
            vec_steps = cfg.epochs * (cfg.cycles + cfg.test_rollouts) * T
            sel_calls = cfg.epochs * cfg.cycles * (cfg.batches + (1 if cfg.cher.select_normalizer else 0))
            seconds = LOOP_OVERHEAD * (vec_steps * (cfg.n_envs * t_step + t_act) + grads * t_upd
                                       + (sel_calls * t_sel if cfg.method == "cher" else 0.0))
        n = len(seeds)
        out.append(TrialBudget(point, seeds, cfg.env, cfg.method, cfg.workers, cfg.epochs, n * steps,
                               n * test_steps, n * grads, n * seconds))
    notes = sorted(set(rates.notes))
    if measure:
        for env_id, t in rates.step.items():
            notes.append(f"measured here: {env_id} {1e3 * t:.3f} ms per env step")
        for (key, b), t in rates.upd.items():
            notes.append(f"measured here: update of batch {b} (obs {key[0]}, goal {key[1]}) {1e3 * t:.2f} ms")
        sel: dict[tuple, list[float]] = {}
        for skey, t in rates.sel.items():
            if skey[0] == "cher" and t:
                sel.setdefault((skey[1], skey[2]), []).append(1e3 * t)
        for (env_id, w), ts in sel.items():
            span = f"{min(ts):.2f}" if len(ts) == 1 else f"{min(ts):.2f}–{max(ts):.2f}"
            notes.append(f"measured here: CHER selection, {env_id}, {w} worker(s) {span} ms per call")
        notes.append(f"load average {os.getloadavg()[0]:.2f} while measuring (other load slows these rates)")
    return out, notes


def format_plan(spec: SweepSpec, budgets: list[TrialBudget], notes: list[str], cpus: int | None = None) -> str:
    keys: list[str] = []
    for b in budgets:
        keys += [k for k in b.point if k not in keys and k not in ("env", "method")]
    head = ["#", "env", "method", *keys, "seeds", "epochs", "env_steps", "grad_steps", "core_min"]
    lines = []
    for i, b in enumerate(budgets):
        lines.append([str(i), b.env, b.method, *(str(b.point.get(k, "")) for k in keys),
                      ",".join(map(str, b.seeds)), str(b.epochs), f"{b.env_steps:,}", f"{b.grad_steps:,}",
                      f"{b.seconds / 60:.1f}"])
    widths = [max(len(h), *(len(r[j]) for r in lines)) for j, h in enumerate(head)]
    fmt = lambda r: "  ".join(c.rjust(w) if j >= len(head) - 4 else c.ljust(w)  # noqa: E731
                              for j, (c, w) in enumerate(zip(r, widths)))
    steps = sum(b.env_steps for b in budgets)
    test = sum(b.test_env_steps for b in budgets)
    grads = sum(b.grad_steps for b in budgets)
    core_h = sum(b.seconds for b in budgets) * spec.resources["cpu"] / 3600
    cpus = cpus or os.cpu_count() or 1
    conc = max(1, int(cpus // spec.resources["cpu"]))
    kind = "trials" if spec.search is None else f"trials (Optuna samples × {spec.search.seeds_per_trial} seeds; " \
                                                "an upper bound, pruning stops some early)"
    out = [f"sweep {spec.name} ({spec.scale} scale): {len(budgets)} {kind}", fmt(head), *map(fmt, lines),
           f"total: {steps:,} training env steps (+ {test:,} test), {grads:,} gradient steps, "
           f"≈ {core_h:.2f} core-hours (≈ {core_h / conc:.2f} h wall at {conc} trial(s) at once on {cpus} CPUs)",
           f"estimate = {LOOP_OVERHEAD} × (env steps × step time + policy calls + updates + CHER selections)"]
    out += [f"  {n}" for n in notes]
    return "\n".join(out)
