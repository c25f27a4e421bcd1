"""Every knob of a training run, as frozen dataclasses validated once at load.

A run's configuration is built in layers, lowest first:

1. the dataclass defaults below (docs/algorithm.md A1, B1, C5: the authors' code);
2. the env preset (``ENV_PRESETS``): λ0 = 0 for Block, the rotation slice, ...;
3. the scale preset (``SCALE_PRESETS`` × env family): budgets only
   (epochs, cycles, batches, workers, test rollouts, buffer);
4. the user's nested dict / YAML.

``TrainConfig.from_dict`` does the layering and raises one ``ConfigError``
naming the dotted key, the value and what is allowed (``cher_sweep.schema``'s validator, which also
reads the sweep spec's sections and the plan files). Below the schema: the presets, the resolution of
η, and a trial's identity (``group_id``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field
from typing import Any, Literal, Mapping

from .schema import ConfigError, check_literal, from_mapping, in_range, positive, suggest
from .yamlutil import deep_merge, unflatten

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

# Seeds are a uint32: what numpy's legacy generators, Optuna's sampler and Tune's loggers all take.
MAX_SEED = 2**32 - 1

PAPER_ENVS = (
    "FetchReach-v4",
    "HandReach-v3",
    "HandManipulateBlockRotateXYZ-v1",
    "HandManipulateEggFull-v1",
    "HandManipulatePenRotate-v1",
)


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
        positive(p, self, "hidden", "layers", "q_lr", "pi_lr", "max_u", "clip_obs", "norm_eps", "norm_clip")
        in_range(p, self, "polyak", 0.0, 1.0)
        in_range(p, self, "action_l2", 0.0, math.inf)
        if self.gamma != "auto":
            in_range(p, self, "gamma", 0.0, 1.0, high_open=True)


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
        positive(p, self, "candidates", "selected", "m")
        if self.selected > self.candidates:
            raise ConfigError(f"{p}selected", self.selected, f"must be ≤ {p}candidates = {self.candidates}")
        if self.m > self.candidates:
            raise ConfigError(f"{p}m", self.m, f"must be ≤ {p}candidates = {self.candidates}")
        in_range(p, self, "lambda0", 0.0, math.inf)
        in_range(p, self, "eta", 0.0, math.inf)
        if self.eta_form == "per_epoch":
            in_range(p, self, "lambda_growth_per_epoch", 1.0, math.inf, high_open=True)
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
        in_range(p, self, "temperature", 0.0, math.inf)
        positive(p, self, "clip_energy")
        for k in ("w_potential", "w_linear", "w_rotational"):
            in_range(p, self, k, 0.0, math.inf)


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
        positive(p, self, "epochs", "cycles", "batches", "batch_size", "workers", "rollouts_per_worker",
                  "test_rollouts", "buffer_size", "replay_k")
        in_range(p, self, "random_eps", 0.0, 1.0)
        in_range(p, self, "noise_eps", 0.0, math.inf)
        if not 0 <= self.seed <= MAX_SEED:
            raise ConfigError("seed", self.seed, f"allowed: an integer in [0, 2**32 - 1 = {MAX_SEED}]")
        if not self.env.startswith(("Fetch", "Hand")):
            raise ConfigError(
                "env", self.env,
                f"allowed: a gymnasium-robotics goal env id such as {', '.join(PAPER_ENVS)}"
                + suggest(self.env, PAPER_ENVS),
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


def _resolve(user: dict[str, Any]) -> TrainConfig:
    top = {f.name for f in dataclasses.fields(TrainConfig)}
    for k in user:
        if k not in top:
            raise ConfigError(k, user[k], "unknown key" + suggest(k, top, always_list=True))
    env = user.get("env", TrainConfig.env)
    if not isinstance(env, str):
        raise ConfigError("env", env, "allowed: a string env id")
    scale = user.get("scale", TrainConfig.scale)
    check_literal("scale", scale, Scale)
    layered: dict[str, Any] = {}
    layered = deep_merge(layered, ENV_PRESETS.get(env, {}))
    layered = deep_merge(layered, SCALE_PRESETS[scale][env_family(env)])
    cher_user = user.get("cher", {})
    if isinstance(cher_user, Mapping):
        variant = cher_user.get("variant", "authors")
        check_literal("cher.variant", variant, CherVariant)
        layered = deep_merge(layered, {"cher": CHER_VARIANT_DEFAULTS[variant]})
        if variant == "paper" and "graph_k" not in cher_user:
            cand = cher_user.get("candidates", CherConfig.candidates)
            if isinstance(cand, int) and cand > 1:
                layered = deep_merge(layered, {"cher": {"graph_k": max(1, math.ceil(math.log2(cand)))}})
    layered = deep_merge(layered, user)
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
    d = deep_merge(dict(base), unflatten(dict(point)))
    d = deep_merge(d, overrides)
    d["scale"], d["seed"] = scale, int(seed)
    return d


def constant_lambda(cfg: TrainConfig) -> TrainConfig:
    """The same run as a fixed-λ configuration where λ never moves, else ``cfg`` itself.

    λ = λ0·(1 + η)^s (``CherSelector``): with λ0 = 0 it is 0 under any η and schedule, and with η = 0 it
    is λ0 — bit for bit what ``lambda_schedule: fixed`` at that λ computes, since the schedule acts on
    nothing but λ. Under ``fixed``, λ0, η and their pace act on nothing: they take the values a fixed-λ
    spec leaves them at (λ0 = 1, the authors' growth per epoch, η resolved from it), so every way of
    writing one fixed λ is one configuration (``tests/analysis/test_identities.py`` trains each pair)."""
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


