"""Every knob of a training run, as frozen dataclasses validated once at load.

A run's configuration is built in layers, lowest first:

1. the dataclass defaults below (docs/algorithm.md A1, B1, C5: the authors' code);
2. the env preset (``ENV_PRESETS``): λ0 = 0 for Block, the rotation slice, ...;
3. the scale preset (``SCALE_PRESETS`` × env family): budgets only
   (epochs, cycles, batches, workers, test rollouts, buffer);
4. the user's nested dict / YAML.

``TrainConfig.from_dict`` does the layering and raises one ``ConfigError``
naming the dotted key, the value and what is allowed. Its validator, ``from_mapping``
(the types of a frozen dataclass's fields, ``Annotated[T, Allowed(...)]`` for the rest),
also reads the sweep spec's sections (cher_sweep.sweep.spec).
"""

from __future__ import annotations

import collections.abc
import dataclasses
import difflib
import hashlib
import json
import math
import re
import reprlib
import typing
from dataclasses import dataclass, field
from typing import Any, Callable, Literal, Mapping

Method = Literal["ddpg", "her", "cher", "herebp"]
Scale = Literal["paper", "laptop", "smoke"]
Device = Literal["cpu", "cuda"]
CherVariant = Literal["authors", "paper"]
Proximity = Literal["distance_penalty", "rbf_to_desired"]
LambdaSchedule = Literal["per_call_epoch_reset", "per_episode", "per_call", "fixed"]
EtaForm = Literal["per_epoch", "per_call"]
ProximityBandwidth = Literal["graph", "to_desired"]
GoalSlice = Literal["auto", "full", "rotation"]
RankMethod = Literal["none", "min", "dense", "average"]
ReplayStrategy = Literal["future", "none"]
# How envs are stepped: gymnasium-robotics' own step(), or cher_sweep.learner.stepping driving its
# MuJoCo model/data directly (bit-identical, faster); both use gymnasium's reset().
EnvBackend = Literal["mujoco", "gymnasium"]

# A train-config section that only its method reads: another method's copy changes nothing about a run.
METHOD_SECTIONS = ("cher", "herebp")

PAPER_ENVS = (
    "FetchReach-v4",
    "HandReach-v3",
    "HandManipulateBlockRotateXYZ-v1",
    "HandManipulateEggFull-v1",
    "HandManipulatePenRotate-v1",
)


# The most characters of a value (and of a key) that an error message shows.
ERROR_VALUE_CHARS = 200
# Seeds are a uint32: what numpy's legacy generators, Optuna's sampler and Tune's loggers all take.
MAX_SEED = 2**32 - 1
# A YAML document (a spec, a --set value) may hold this many values once its aliases are expanded,
# nested this deep: a spec holds a few hundred, ten levels; a "billion laughs" alias bomb, billions.
MAX_YAML_VALUES = 1_000_000
MAX_YAML_DEPTH = 100


def _cut(text: str, limit: int = ERROR_VALUE_CHARS) -> str:
    return text if len(text) <= limit else text[: limit - 1] + "…"


def _small(value: Any, budget: int) -> bool:
    """Whether ``value`` holds at most ``budget`` values (containers and scalars), counted with aliases
    expanded; stops counting at the budget, so a huge or self-referencing value costs no more."""
    stack, n = [value], 0
    while stack:
        v = stack.pop()
        n += 1
        if n > budget:
            return False
        if isinstance(v, Mapping):
            stack.extend(v.keys())
            stack.extend(v.values())
        elif isinstance(v, (list, tuple, set, frozenset)):
            stack.extend(v)
    return True


def short_repr(value: Any, limit: int = ERROR_VALUE_CHARS) -> str:
    """repr(value) for an error message, at most ``limit`` characters, and never built in full for a
    big value: the repr of a YAML alias bomb (a small graph of shared lists) is exponentially long."""
    if isinstance(value, str):
        return _cut(repr(value[: limit + 1]), limit)
    if _small(value, 500):
        return _cut(repr(value), limit)
    r = reprlib.Repr()
    r.maxlevel, r.maxlist, r.maxtuple, r.maxdict, r.maxset = 3, 6, 6, 6, 6
    r.maxstring = r.maxother = limit
    return _cut(r.repr(value), limit)


class ConfigError(ValueError):
    """A user mistake in a configuration: one line, names the dotted key; the value shown is cut to
    ERROR_VALUE_CHARS characters (the whole value stays in ``.value``)."""

    def __init__(self, key: str, value: Any, allowed: str, source: str | None = None):
        self.key, self.value, self.allowed, self.source = key, value, allowed, source
        where = f"{source}: " if source else ""
        super().__init__(f"{where}{_cut(str(key))}: got {short_repr(value)}; {allowed}")

    def with_source(self, source: str) -> "ConfigError":
        return ConfigError(self.key, self.value, self.allowed, source)


# --------------------------------------------------------------------------------------
# sections


@dataclass(frozen=True)
class DDPGConfig:
    """docs/algorithm.md A1–A3."""

    hidden: int = 256
    layers: int = 3
    q_lr: float = 1e-3
    pi_lr: float = 1e-3
    polyak: float = 0.95
    action_l2: float = 1.0
    max_u: float = 1.0
    clip_obs: float = 200.0
    norm_eps: float = 0.01
    norm_clip: float = 5.0
    # "auto" is γ = 1 − 1/T (A1); a float fixes it.
    gamma: float | Literal["auto"] = "auto"
    # Targets are clipped to [−1/(1−γ), 0] (A3); False lifts the upper bound.
    clip_pos_returns: bool = True
    clip_return: bool = True
    test_with_polyak: bool = False

    def _check(self, p: str) -> None:
        _positive(p, self, "hidden", "layers", "q_lr", "pi_lr", "max_u", "clip_obs", "norm_eps", "norm_clip")
        _in_range(p, self, "polyak", 0.0, 1.0)
        _in_range(p, self, "action_l2", 0.0, math.inf)
        if self.gamma != "auto":
            _in_range(p, self, "gamma", 0.0, 1.0, high_open=True)


# The authors' η (B1) and the budget it was tuned at: 50 cycles × (1 normaliser + 40 batch) sampler
# calls per epoch (B4), so λ at an epoch's last call is λ0·(1 + η)^2049 ≈ 1.227·λ0.
AUTHORS_ETA = 1e-4
PAPER_SAMPLER_CALLS_PER_EPOCH = 50 * (1 + 40)
AUTHORS_LAMBDA_GROWTH_PER_EPOCH = math.exp((PAPER_SAMPLER_CALLS_PER_EPOCH - 1) * math.log1p(AUTHORS_ETA))


@dataclass(frozen=True)
class CherConfig:
    """docs/algorithm.md B. ``variant`` only sets the defaults of the other keys."""

    variant: CherVariant = "authors"
    candidates: int = 128
    selected: int = 64
    m: int = 3
    lambda0: float = 1.0
    # How λ's pace is given (B4). per_epoch: λ grows by lambda_growth_per_epoch over an epoch (with the
    # per-epoch reset: from its first sampler call to its last; without: from one epoch to the next),
    # and the per-update factor η follows from the budget (``lambda_steps_per_epoch``), so every scale
    # preset keeps the paper scale's λ trajectory per epoch; the default growth is the authors' η = 1e-4
    # at the paper's 2 050 calls per epoch (at paper scale η resolves to 1e-4). per_call: η is given as is
    # (the authors' form; the trajectory then shrinks with the budget: ×1.04 per epoch at 10 cycles).
    # After resolution both fields hold the run's values, the given one and the derived one, and both
    # are recorded with every result.
    eta_form: EtaForm = "per_epoch"
    eta: float = AUTHORS_ETA
    lambda_growth_per_epoch: float = AUTHORS_LAMBDA_GROWTH_PER_EPOCH
    lambda_schedule: LambdaSchedule = "per_call_epoch_reset"
    # Used when lambda_schedule == "fixed"; math.inf means proximity-only ranking (B5.11).
    fixed_lambda: float = 1.0
    graph_k: int = 1
    self_similarity: bool = False
    proximity: Proximity = "distance_penalty"
    # σ of rbf_to_desired's sim(X, D) (Eq. 4; the paper leaves it open). graph: the kNN graph's σ, the
    # mean 1-NN distance between candidates (B5.4), small next to goal-to-desired distances, so sim ≈ 0
    # unless X = D. to_desired: the mean ‖X − D‖ over the call's candidates, a scale that fits them.
    proximity_bandwidth: ProximityBandwidth = "graph"
    # Relabel every candidate of the pool with a future achieved goal (Alg. 2 draws hindsight goals for
    # the whole minibatch; B5.7). False: HER's future_p, so ~20 % keep their desired goal (code, B2).
    relabel_all: bool = False
    coverage_quirk: bool = True
    goal_slice: GoalSlice = "auto"
    # Normaliser samples go through the selector too (B2); False gives them plain HER samples.
    select_normalizer: bool = True

    def _check(self, p: str) -> None:
        _positive(p, self, "candidates", "selected", "m")
        if self.selected > self.candidates:
            raise ConfigError(f"{p}selected", self.selected, f"must be ≤ {p}candidates = {self.candidates}")
        if self.m > self.candidates:
            raise ConfigError(f"{p}m", self.m, f"must be ≤ {p}candidates = {self.candidates}")
        _in_range(p, self, "lambda0", 0.0, math.inf)
        _in_range(p, self, "eta", 0.0, math.inf)
        if self.eta_form == "per_epoch":
            _in_range(p, self, "lambda_growth_per_epoch", 1.0, math.inf, high_open=True)
        if not (self.fixed_lambda >= 0.0):
            raise ConfigError(f"{p}fixed_lambda", self.fixed_lambda, "allowed: a float ≥ 0, or inf (proximity only)")
        if self.graph_k < 1 or self.graph_k >= self.candidates:
            raise ConfigError(f"{p}graph_k", self.graph_k, f"allowed: 1 ≤ graph_k < candidates = {self.candidates}")


CHER_VARIANT_DEFAULTS: dict[str, dict[str, Any]] = {
    "authors": {},
    # Eq. 1–7 and Alg. 1–2 as written; graph_k = ⌈log2 |B|⌉ is filled in at resolve time.
    "paper": {
        "self_similarity": True,
        "proximity": "rbf_to_desired",
        "proximity_bandwidth": "to_desired",
        "relabel_all": True,
        "lambda_schedule": "per_episode",
        "coverage_quirk": False,
        "select_normalizer": False,
    },
}


@dataclass(frozen=True)
class HerebpConfig:
    """docs/algorithm.md C (defaults of the CHER copy, C5)."""

    temperature: float = 1.0
    rank_method: RankMethod = "none"
    w_potential: float = 1.0
    w_linear: float = 1.0
    w_rotational: float = 1.0
    clip_energy: float = 999.0
    # Keep the wrapped Euler angles of the reference code (C2); False unwraps them.
    legacy_hand_energy: bool = True

    def _check(self, p: str) -> None:
        _in_range(p, self, "temperature", 0.0, math.inf)
        _positive(p, self, "clip_energy")
        for k in ("w_potential", "w_linear", "w_rotational"):
            _in_range(p, self, k, 0.0, math.inf)


@dataclass(frozen=True)
class TrainConfig:
    env: str = "FetchReach-v4"
    method: Method = "her"
    seed: int = 0
    scale: Scale = "paper"
    device: Device = "cpu"
    env_backend: EnvBackend = "mujoco"
    # budgets (the scale preset sets these)
    epochs: int = 50
    cycles: int = 50
    batches: int = 40
    batch_size: int = 64
    workers: int = 1
    rollouts_per_worker: int = 2
    test_rollouts: int = 10
    buffer_size: int = 1_000_000
    # exploration (A6)
    random_eps: float = 0.3
    noise_eps: float = 0.2
    # relabelling (A8)
    replay_strategy: ReplayStrategy = "future"
    replay_k: int = 4
    # Reproduce gymnasium-robotics' (and gym 0.12's) wrong batched Pen reward (docs/algorithm.md D).
    legacy_pen_reward: bool = False
    # Epochs (1-based, like the reported ``epoch``) at which a selection snapshot is saved.
    snapshot_epochs: tuple[int, ...] = ()
    ddpg: DDPGConfig = field(default_factory=DDPGConfig)
    cher: CherConfig = field(default_factory=CherConfig)
    herebp: HerebpConfig = field(default_factory=HerebpConfig)

    # ---- derived ------------------------------------------------------------------
    @property
    def future_p(self) -> float:
        """Share of relabelled samples: 1 − 1/(1+k) (A8); 0 for plain DDPG."""
        if self.method == "ddpg" or self.replay_strategy == "none":
            return 0.0
        return 1.0 - 1.0 / (1.0 + self.replay_k)

    @property
    def n_envs(self) -> int:
        return self.workers * self.rollouts_per_worker

    def to_dict(self) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        d["snapshot_epochs"] = list(self.snapshot_epochs)
        return d

    def _check(self, p: str = "") -> None:
        _positive(p, self, "epochs", "cycles", "batches", "batch_size", "workers", "rollouts_per_worker",
                  "test_rollouts", "buffer_size", "replay_k")
        _in_range(p, self, "random_eps", 0.0, 1.0)
        _in_range(p, self, "noise_eps", 0.0, math.inf)
        if not 0 <= self.seed <= MAX_SEED:
            raise ConfigError("seed", self.seed, f"allowed: an integer in [0, 2**32 - 1 = {MAX_SEED}]")
        if not self.env.startswith(("Fetch", "Hand")):
            raise ConfigError(
                "env", self.env,
                f"allowed: a gymnasium-robotics goal env id such as {', '.join(PAPER_ENVS)}"
                + _suggest(self.env, PAPER_ENVS),
            )
        for e in self.snapshot_epochs:
            if e < 1:
                raise ConfigError("snapshot_epochs", self.snapshot_epochs, "allowed: epoch numbers ≥ 1")
        self.ddpg._check("ddpg.")
        self.cher._check("cher.")
        self.herebp._check("herebp.")

    # ---- construction -------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping[str, Any] | None = None, source: str | None = None) -> "TrainConfig":
        """Layer defaults → env preset → scale preset → ``d`` and validate.

        Raises ConfigError (one line, dotted key) on any bad key or value.
        """
        try:
            return _resolve(dict(d or {}))
        except ConfigError as e:
            raise (e.with_source(source) if source else e) from None


# --------------------------------------------------------------------------------------
# presets

def env_family(env: str) -> Literal["fetch", "hand_reach", "hand_manipulate"]:
    if env.startswith("Fetch"):
        return "fetch"
    if env.startswith("HandReach"):
        return "hand_reach"
    return "hand_manipulate"


# Algorithm settings the paper ties to an env (Fig. 3: λ0 = 0 for Block, 1 elsewhere).
ENV_PRESETS: dict[str, dict[str, Any]] = {
    "HandManipulateBlockRotateXYZ-v1": {"cher": {"lambda0": 0.0}},
}

# Budgets only. Fetch at paper scale: 1 worker (E); the authors' code gives FetchReach
# 50 cycles because its 10-cycle override is keyed to an env id it never runs (A1);
# set cycles: 10 for the upstream-baselines budget.
SCALE_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {
        "fetch": {"epochs": 50, "cycles": 50, "batches": 40, "workers": 1, "test_rollouts": 10},
        "hand_reach": {"epochs": 50, "cycles": 50, "batches": 40, "workers": 20, "test_rollouts": 10},
        "hand_manipulate": {"epochs": 50, "cycles": 50, "batches": 40, "workers": 20, "test_rollouts": 10},
    },
    # laptop: the smallest budgets where the reference (HER) is neither at 0 nor at 1, so that faster
    # learning can show; how each was found and what HER scores there: reports/budgets.md (FetchReach) and
    # reports/handreach_calibration/budgets.md (HandReach: the paper's shape for 10 epochs, generated by
    # python -m analysis.calibration from reports/data/handreach_calibration).
    "laptop": {
        "fetch": {"epochs": 5, "cycles": 2, "batches": 40, "workers": 1, "test_rollouts": 50},
        "hand_reach": {"epochs": 10, "cycles": 50, "batches": 40, "workers": 20, "test_rollouts": 10},
        "hand_manipulate": {"epochs": 10, "cycles": 10, "batches": 40, "workers": 2, "test_rollouts": 5},
    },
    "smoke": {
        "fetch": {"epochs": 2, "cycles": 2, "batches": 5, "workers": 1, "test_rollouts": 1, "buffer_size": 20_000},
        "hand_reach": {"epochs": 2, "cycles": 2, "batches": 5, "workers": 1, "test_rollouts": 1, "buffer_size": 20_000},
        "hand_manipulate": {"epochs": 2, "cycles": 2, "batches": 5, "workers": 1, "test_rollouts": 1, "buffer_size": 20_000},
    },
}


def rotation_slice_default(env: str) -> bool:
    """CHER's ROTATION goal type (B1/B3) is for the rotate-only tasks, Block and Pen."""
    return env_family(env) == "hand_manipulate" and ("Rotate" in env)


def _deep_merge(base: dict, over: Mapping) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, Mapping) and isinstance(out.get(k), Mapping):
            out[k] = _deep_merge(dict(out[k]), v)
        else:
            out[k] = v
    return out


def _resolve(user: dict[str, Any]) -> TrainConfig:
    top = {f.name for f in dataclasses.fields(TrainConfig)}
    for k in user:
        if k not in top:
            raise ConfigError(k, user[k], "unknown key" + _suggest(k, top, always_list=True))
    env = user.get("env", TrainConfig.env)
    if not isinstance(env, str):
        raise ConfigError("env", env, "allowed: a string env id")
    scale = user.get("scale", TrainConfig.scale)
    _check_literal("scale", scale, Scale)
    layered: dict[str, Any] = {}
    layered = _deep_merge(layered, ENV_PRESETS.get(env, {}))
    layered = _deep_merge(layered, SCALE_PRESETS[scale][env_family(env)])
    cher_user = user.get("cher", {})
    if isinstance(cher_user, Mapping):
        variant = cher_user.get("variant", "authors")
        _check_literal("cher.variant", variant, CherVariant)
        layered = _deep_merge(layered, {"cher": CHER_VARIANT_DEFAULTS[variant]})
        if variant == "paper" and "graph_k" not in cher_user:
            cand = cher_user.get("candidates", CherConfig.candidates)
            if isinstance(cand, int) and cand > 1:
                layered = _deep_merge(layered, {"cher": {"graph_k": max(1, math.ceil(math.log2(cand)))}})
    layered = _deep_merge(layered, user)
    cfg = from_mapping(TrainConfig, layered)
    cfg._check()
    cfg = _resolve_eta(cfg, cher_user if isinstance(cher_user, Mapping) else {})
    return cfg


def lambda_steps_per_epoch(cfg: TrainConfig) -> int:
    """The η-steps that cher.lambda_growth_per_epoch spans: λ_end = λ_start·(1 + η)^steps (B4).

    One step per sampler call that goes through the selection: cycles·(batches + 1) per epoch with
    the normaliser's (B2), cycles·batches without; per_episode: R per cycle (one per stored episode).
      per_call_epoch_reset (and fixed, where η is unused): from the epoch's first call to its last,
        calls − 1 steps: the sawtooth's height, λ at the last call of every epoch = λ0·growth.
      per_call, per_episode (never reset): from one epoch's start to the next, all of the epoch's
        steps: λ at the start of epoch e = λ0·growth^(e − 1).
    """
    c = cfg.cher
    if c.lambda_schedule == "per_episode":
        return cfg.cycles * cfg.rollouts_per_worker
    calls = cfg.cycles * (cfg.batches + int(c.select_normalizer))
    return calls if c.lambda_schedule == "per_call" else calls - 1


def _resolve_eta(cfg: TrainConfig, cher_user: Mapping[str, Any]) -> TrainConfig:
    """Fill in the derived one of cher.eta and cher.lambda_growth_per_epoch (see CherConfig.eta_form).

    A derived key the user also gave must agree with what it derives to (a round trip of a resolved
    config does); anything else is a mistake that would otherwise be ignored silently.
    """
    c = cfg.cher
    steps = lambda_steps_per_epoch(cfg)
    if c.eta_form == "per_epoch":
        if steps > 0:
            eta = math.expm1(math.log(c.lambda_growth_per_epoch) / steps)
        elif c.lambda_growth_per_epoch == 1.0 or cfg.method != "cher" or c.lambda_schedule == "fixed":
            eta = 0.0
        else:
            raise ConfigError("cher.lambda_growth_per_epoch", c.lambda_growth_per_epoch,
                              f"allowed: 1.0 with this budget: λ takes one value per epoch ({c.lambda_schedule}, "
                              f"one sampler call per epoch); set cher.eta_form: per_call to give η per update")
        if "eta" in cher_user and not math.isclose(float(c.eta), eta, rel_tol=1e-9, abs_tol=1e-300):
            raise ConfigError("cher.eta", cher_user["eta"],
                              f"allowed: only with cher.eta_form: per_call (with per_epoch, η = {eta:.6g} follows "
                              f"from cher.lambda_growth_per_epoch = {c.lambda_growth_per_epoch:.6g} over {steps} "
                              f"λ steps per epoch)")
        return dataclasses.replace(cfg, cher=dataclasses.replace(c, eta=eta))
    try:
        growth = math.exp(steps * math.log1p(c.eta))
    except OverflowError:
        growth = math.inf
    if "lambda_growth_per_epoch" in cher_user and not math.isclose(c.lambda_growth_per_epoch, growth, rel_tol=1e-9):
        raise ConfigError("cher.lambda_growth_per_epoch", cher_user["lambda_growth_per_epoch"],
                          f"allowed: only with cher.eta_form: per_epoch (with per_call, the growth = {growth:.6g} "
                          f"follows from cher.eta = {c.eta:.6g} over {steps} λ steps per epoch)")
    return dataclasses.replace(cfg, cher=dataclasses.replace(c, lambda_growth_per_epoch=growth))


# --------------------------------------------------------------------------------------
# one trial's config, as the sweep layer builds and names it


def train_dict(base: Mapping, point: Mapping, overrides: Mapping, scale: str, seed: int) -> dict[str, Any]:
    """The training-config dict of one run: base ← grid point (dotted keys) ← --set overrides, + scale, seed."""
    d = _deep_merge(dict(base), unflatten(dict(point)))
    d = _deep_merge(d, overrides)
    d["scale"], d["seed"] = scale, int(seed)
    return d


def constant_lambda(cfg: TrainConfig) -> TrainConfig:
    """The same run as a fixed-λ configuration where λ never moves, else ``cfg`` itself.

    λ = λ0·(1 + η)^s (``CherSelector``): with λ0 = 0 it is 0 under any η and schedule, and with η = 0 it
    is λ0 — bit for bit what ``lambda_schedule: fixed`` at that λ computes, since the schedule acts on
    nothing but λ. Under ``fixed``, λ0, η and their pace act on nothing: they take the values a fixed-λ
    spec leaves them at (λ0 = 1, the authors' growth per epoch, η resolved from it), so every way of
    writing one fixed λ is one configuration (``tests/test_identities.py`` trains each pair)."""
    c = cfg.cher
    if cfg.method != "cher":
        return cfg
    if c.lambda_schedule != "fixed" and (c.lambda0 == 0 or c.eta == 0):
        c = dataclasses.replace(c, lambda_schedule="fixed", fixed_lambda=float(c.lambda0))
    if c.lambda_schedule != "fixed":
        return cfg
    defaults = CherConfig()
    c = dataclasses.replace(c, lambda0=defaults.lambda0, eta_form=defaults.eta_form,
                            lambda_growth_per_epoch=defaults.lambda_growth_per_epoch)
    return _resolve_eta(dataclasses.replace(cfg, cher=c), {})


def canonical_config(cfg: TrainConfig, written: bool = False) -> dict[str, Any]:
    """The training config as it acts, without its seed: another method's section is dropped, so
    `method: [her, cher] × cher.lambda0: [...]` gives one HER configuration, not one per λ0, and a
    constant λ is written one way (``constant_lambda``: λ0 = 0, η = 0 and ``fixed`` are one config;
    ``written``: as given, the form runs trained before that rule recorded)."""
    d = (cfg if written else constant_lambda(cfg)).to_dict()
    d.pop("seed")
    for section in METHOD_SECTIONS:
        if d.get("method") != section:
            d.pop(section, None)
    return d


def group_id(cfg: TrainConfig) -> str:
    """Identifies a configuration: the same for every seed of it (a hash of its canonical config)."""
    blob = json.dumps(canonical_config(cfg), sort_keys=True, default=str)
    return hashlib.sha1(blob.encode()).hexdigest()[:12]


def group_ids(cfg: TrainConfig) -> tuple[str, ...]:
    """Every id runs of this configuration may carry: ``group_id``, and the id of the config as written
    (``canonical_config(written=True)``) where it differs — what a run of a λ0 = 0 or η = 0 config
    recorded before the constant-λ rule (the committed sweeps' and plans' runs)."""
    blob = json.dumps(canonical_config(cfg, written=True), sort_keys=True, default=str)
    written = hashlib.sha1(blob.encode()).hexdigest()[:12]
    now = group_id(cfg)
    return (now,) if written == now else (now, written)


@dataclass(frozen=True)
class Allowed:
    """What a field allows beyond its type: ``Annotated[T, Allowed(...), ...]``.

    ``text`` follows "allowed: " in the error. The first Allowed of a field also speaks for a value
    that is not a T, so "not an integer" and "an integer < 1" read as one rule; then each Allowed with
    ``ok`` (a predicate) or ``among`` (the values it may take; a near miss gets a did-you-mean) checks
    the coerced value, in order. Its error shows the value as written ("[0, 1]", not "(0, 1)").
    """

    text: str
    ok: Callable[[Any], bool] | None = None
    among: tuple[str, ...] = ()

    def check(self, key: str, written: Any, value: Any) -> None:
        if self.among and value not in self.among:
            hint = _suggest(value, self.among) if isinstance(value, str) else ""
            raise ConfigError(key, written, f"allowed: {self.text}{hint}")
        if self.ok is not None and not self.ok(value):
            raise ConfigError(key, written, f"allowed: {self.text}")


def from_mapping(cls, d: Any, prefix: str = ""):
    """Build the frozen dataclass ``cls`` from a mapping, every value coerced to its field's type.

    The one validator of every configuration section (TrainConfig's, the sweep spec's): an unknown
    key gets a did-you-mean, a missing field without a default is read as None (so its type's own
    error names it), a nested dataclass is built the same way one dotted level down. A class may say
    what a value that is no mapping should be with ``MAPPING_ALLOWED: ClassVar[str]`` ("{keys}": its
    keys in order). Cross-field rules stay with the caller (TrainConfig._check). Raises ConfigError.
    """
    fields = {f.name: f for f in dataclasses.fields(cls)}
    if not isinstance(d, Mapping):
        what = getattr(cls, "MAPPING_ALLOWED", "a mapping of keys").format(keys=", ".join(fields))
        raise ConfigError(prefix.rstrip(".") or "<root>", d, f"allowed: {what}")
    hints = typing.get_type_hints(cls, include_extras=True)
    kwargs = {}
    for k, v in d.items():
        if k not in fields:
            raise ConfigError(prefix + str(k), v, "unknown key" + _suggest(str(k), fields, always_list=True))
        kwargs[k] = coerce(prefix + k, v, hints[k])
    for name, f in fields.items():
        if name not in kwargs and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            kwargs[name] = coerce(prefix + name, None, hints[name])
    return cls(**kwargs)


def _about_itself(error_key: str, key: str) -> bool:
    """Whether an error is about the value at ``key`` (or an item of its list), not a named part of it."""
    return error_key == key or error_key.startswith(key + "[")


def coerce(key: str, v: Any, t: Any) -> Any:
    """``v`` as the type ``t`` (a field's annotation), or a ConfigError naming ``key``."""
    origin = typing.get_origin(t)
    args = typing.get_args(t)
    if t is Any:
        return v
    if dataclasses.is_dataclass(t):
        return from_mapping(t, v, key + ".")
    if origin is typing.Annotated:
        rules = [a for a in t.__metadata__ if isinstance(a, Allowed)]
        try:
            out = coerce(key, v, args[0])
        except ConfigError as e:
            if rules and _about_itself(e.key, key):
                raise ConfigError(key, v, f"allowed: {rules[0].text}") from None
            raise
        for r in rules:
            r.check(key, v, out)
        return out
    if origin is typing.Union or (origin is not None and str(origin) == "<class 'types.UnionType'>"):
        if type(None) in args:  # Optional: null is "not given"; any other value must be the one type
            rest = tuple(a for a in args if a is not type(None))
            return None if v is None else coerce(key, v, rest[0] if len(rest) == 1 else typing.Union[rest])
        errors = []
        for a in args:
            try:
                return coerce(key, v, a)
            except ConfigError as e:
                errors.append(e.allowed.removeprefix("allowed: "))
        raise ConfigError(key, v, "allowed: " + " or ".join(errors))
    if origin is Literal:
        return _check_literal(key, v, t)
    if t is bool:
        if isinstance(v, bool):
            return v
        raise ConfigError(key, v, "allowed: true or false")
    if t is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ConfigError(key, v, "allowed: an integer")
        return v
    if t is float:
        if isinstance(v, str):
            # PyYAML reads 1e-4 (no dot) as a string; accept any float spelling, inf included.
            try:
                v = float(v.strip().lstrip("+").replace(".inf", "inf"))
            except ValueError:
                raise ConfigError(key, v, "allowed: a number") from None
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ConfigError(key, v, "allowed: a number")
        if math.isnan(v):
            raise ConfigError(key, v, "allowed: a number, not NaN")
        return float(v)
    if t is str:
        if not isinstance(v, str):
            raise ConfigError(key, v, "allowed: a string")
        return v
    if origin is tuple:
        if not isinstance(v, (list, tuple)):
            raise ConfigError(key, v, "allowed: a list of integers")
        return tuple(coerce(f"{key}[{i}]", x, args[0]) for i, x in enumerate(v))
    if origin is list:
        if not isinstance(v, list):
            raise ConfigError(key, v, "allowed: a list")
        return [coerce(f"{key}[{i}]", x, args[0]) for i, x in enumerate(v)]
    if origin is collections.abc.Mapping:
        if not isinstance(v, Mapping):
            raise ConfigError(key, v, "allowed: a mapping")
        return {k: coerce(f"{key}.{k}", x, args[1]) for k, x in v.items()}
    raise TypeError(f"config type {t!r} of {key} is not handled")  # a bug in this module, not user input


def _check_literal(key: str, v: Any, lit: Any) -> Any:
    allowed = typing.get_args(lit)
    if v not in allowed or isinstance(v, bool):
        s = _suggest(str(v), [str(a) for a in allowed]) if isinstance(v, str) else ""
        raise ConfigError(key, v, "allowed: " + " | ".join(map(str, allowed)) + s)
    return v


def _suggest(word: str, options, always_list: bool = False) -> str:
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    if close:
        return f" (did you mean {close[0]!r}?)"
    if always_list:
        return "; allowed keys: " + ", ".join(sorted(options))
    return ""


def _positive(prefix: str, obj: Any, *names: str) -> None:
    for n in names:
        v = getattr(obj, n)
        if not v > 0:
            raise ConfigError(prefix + n, v, "allowed: a value > 0")


def _in_range(prefix: str, obj: Any, name: str, lo: float, hi: float, high_open: bool = False) -> None:
    v = getattr(obj, name)
    ok = lo <= v < hi if high_open else lo <= v <= hi
    if not ok:
        bracket = ")" if high_open else "]"
        raise ConfigError(prefix + name, v, f"allowed: a value in [{lo}, {hi}{bracket}")


def flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """{'cher': {'lambda0': 1}} → {'cher.lambda0': 1}."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping):
            out.update(flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def parse_sets(sets: list[str], source: str = "--set") -> dict[str, Any]:
    """['cher.lambda0=0.5', 'epochs=3'] → {'cher.lambda0': 0.5, 'epochs': 3} (flat, dotted); values parsed
    as YAML. A malformed pair is a ConfigError naming ``source``."""
    import yaml

    flat: dict[str, Any] = {}
    for kv in sets:
        if "=" not in kv:
            raise ConfigError(kv, kv, "expected KEY=VALUE", source=source)
        k, v = kv.split("=", 1)
        k = k.strip()
        try:
            flat[k] = load_yaml(v)
        except yaml.YAMLError:
            raise ConfigError(k, v, "the value must parse as YAML", source=source) from None
        except YAMLTooBig as e:
            raise ConfigError(k, v, str(e), source=source) from None
    return flat


class YAMLTooBig(ValueError):
    """A YAML document past MAX_YAML_VALUES values (aliases expanded) or MAX_YAML_DEPTH levels."""


def _yaml_size(root: Any) -> tuple[int, int]:
    """(values, depth) of a composed YAML node graph with its aliases expanded, computed on the graph
    (each node once), so an alias bomb is measured without being built. Raises YAMLTooBig for a
    recursive alias (a node inside itself)."""
    import yaml

    def children(node):
        if isinstance(node, yaml.MappingNode):
            return [c for kv in node.value for c in kv]
        return list(node.value) if isinstance(node, yaml.SequenceNode) else []

    size: dict[int, tuple[int, int]] = {}
    open_: set[int] = set()
    stack = [(root, False)]
    while stack:
        node, closing = stack.pop()
        if closing:
            kids = [size[id(c)] for c in children(node)]
            size[id(node)] = (1 + sum(n for n, _ in kids), 1 + max((d for _, d in kids), default=0))
            open_.discard(id(node))
        elif id(node) in open_:
            raise YAMLTooBig("a recursive YAML alias (a node inside itself); allowed: none")
        elif id(node) not in size:
            open_.add(id(node))
            stack.append((node, True))
            stack.extend((c, False) for c in children(node))
    return size[id(root)]


def load_yaml(text: str) -> Any:
    """yaml.safe_load, refusing (YAMLTooBig) a document past MAX_YAML_VALUES values with its aliases
    expanded or MAX_YAML_DEPTH levels deep, before it is built. Raises yaml.YAMLError for invalid YAML."""
    import yaml
    # PyYAML's scanner takes time quadratic in the flow nesting ([[[[…: a minute for 20,000 levels):
    # count the brackets first. Brackets inside quoted strings count too, which only errs on the safe side.
    depth = 0
    for m in re.finditer(r"[\[\]{}]", text):
        depth += 1 if m.group() in "[{" else -1
        if depth > MAX_YAML_DEPTH:
            raise YAMLTooBig(f"brackets nested more than {MAX_YAML_DEPTH} levels deep; "
                             f"allowed: at most {MAX_YAML_DEPTH} levels")
    loader = yaml.SafeLoader(text)
    try:
        try:
            node = loader.get_single_node()
        except RecursionError:  # PyYAML composes nested collections recursively
            raise YAMLTooBig(f"nested too deeply for the YAML parser; allowed: at most {MAX_YAML_DEPTH} levels") from None
        if node is None:
            return None
        values, depth = _yaml_size(node)
        if depth > MAX_YAML_DEPTH:
            raise YAMLTooBig(f"nested {depth} levels deep; allowed: at most {MAX_YAML_DEPTH} levels")
        if values > MAX_YAML_VALUES:
            raise YAMLTooBig(f"{values:,} values with its YAML aliases expanded; allowed: at most {MAX_YAML_VALUES:,}")
        return loader.construct_document(node)
    finally:
        loader.dispose()


def unflatten(d: Mapping[str, Any]) -> dict[str, Any]:
    """{'cher.lambda0': 1} → {'cher': {'lambda0': 1}}; nested dicts pass through."""
    out: dict[str, Any] = {}
    for k, v in d.items():
        parts = str(k).split(".")
        cur = out
        for p in parts[:-1]:
            cur = cur.setdefault(p, {})
            if not isinstance(cur, dict):
                raise ConfigError(k, v, f"{p} is not a section")
        if isinstance(v, Mapping):
            cur[parts[-1]] = _deep_merge(cur.get(parts[-1], {}), unflatten(v))
        else:
            cur[parts[-1]] = v
    return out
