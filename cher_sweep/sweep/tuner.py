"""SweepSpec → ray.tune.Tuner: the param space, the search (Optuna TPE + pruner), building and
restoring the Tuner, and the closing summary table. Imports Ray; see cher_sweep.sweep.trainable for
what one trial does with its config."""

from __future__ import annotations

import os
from typing import Any, Callable, Mapping

from ray import tune

from .. import metrics as M
from . import trainable as T
from .seed_groups import SPREAD_METRICS
from .spec import SweepSpec
from .storage import experiment_path


def _domain(dom: Mapping[str, Any]):
    t = dom["type"]
    if t == "uniform":
        return tune.uniform(dom["low"], dom["high"])
    if t == "loguniform":
        return tune.loguniform(dom["low"], dom["high"])
    if t == "int":
        return tune.randint(dom["low"], dom["high"] + 1)  # high is inclusive in the spec
    return tune.choice(dom["values"])


def param_space(spec: SweepSpec, extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """Tune's param_space; see cher_sweep.sweep.trainable for the keys."""
    ps: dict[str, Any] = {"sweep": spec.name, "scale": spec.scale, "base": spec.base, "overrides": spec.overrides,
                          "checkpoint_every": spec.checkpoint_every}
    if spec.search is None:
        ps["point"] = tune.grid_search([M.strict(dict(p)) for p in spec.points])  # params.json: λ = ∞ as "inf"
        ps["seed"] = tune.grid_search(spec.seeds)
    else:
        ps["point"] = {k: _domain(d) for k, d in spec.search.space.items()}
        ps["seeds"] = spec.trial_seed_groups[0]
        ps["objective"] = spec.search.metric
    ps.update(extra or {})
    return ps


def _trainable(spec: SweepSpec, fn: Callable | None = None):
    return tune.with_resources(fn or T.train_trial, {"cpu": spec.resources["cpu"], "gpu": spec.resources["gpu"]})


def concurrency(spec: SweepSpec, max_concurrent: int | None, cpus: float | None) -> int:
    """Trials at once: --max-concurrent, else the spec's search.max_concurrent, else what the CPUs allow."""
    n = max_concurrent or (spec.search.max_concurrent if spec.search else None)
    if n is None:
        n = max(1, int((cpus or 1) // spec.resources["cpu"]))
    return max(1, min(n, spec.search.num_samples if spec.search else n))


def startup_trials(num_samples: int, concurrent: int) -> int:
    """TPE's random start: a quarter of the suggestions, no fewer than run at once (those are made
    before any result exists), no more than Optuna's default of 10. The default alone would leave
    2 of 12 suggestions to TPE."""
    return max(1, min(10, max(concurrent, round(num_samples / 4)), num_samples))


def search_components(spec: SweepSpec, max_concurrent: int | None = None, cpus: float | None = None) -> dict[str, Any]:
    """metric, mode, num_samples, search_alg and scheduler of the sweep's TuneConfig.

    Grid: every point × seed once, FIFO. Search: OptunaSearch (TPE, seeded, its random start sized
    to the sample count) behind a ConcurrencyLimiter, so later suggestions learn from finished
    trials; ASHA or the median stopping rule prune on the reported metric, which is the seed median."""
    out: dict[str, Any] = {"metric": None, "mode": None, "num_samples": 1, "search_alg": None, "scheduler": None}
    s = spec.search
    if s is None:
        return out
    import optuna  # noqa: PLC0415
    from ray.tune.search import ConcurrencyLimiter  # noqa: PLC0415
    from ray.tune.search.optuna import OptunaSearch  # noqa: PLC0415
    epochs = spec.train_config(spec.points[0], 0).epochs
    conc = concurrency(spec, max_concurrent, cpus)
    sampler = optuna.samplers.TPESampler(seed=s.seed, n_startup_trials=startup_trials(s.num_samples, conc))
    out.update(metric=s.metric, mode=s.mode, num_samples=s.num_samples,
               search_alg=ConcurrencyLimiter(OptunaSearch(sampler=sampler), max_concurrent=conc))
    if s.pruner == "asha":
        from ray.tune.schedulers import ASHAScheduler  # noqa: PLC0415
        out["scheduler"] = ASHAScheduler(time_attr="training_iteration", max_t=epochs,
                                         grace_period=min(s.grace_period, epochs), reduction_factor=s.reduction_factor)
    elif s.pruner == "median":
        from ray.tune.schedulers import MedianStoppingRule  # noqa: PLC0415
        out["scheduler"] = MedianStoppingRule(time_attr="training_iteration", grace_period=s.grace_period,
                                              min_samples_required=3)
    return out


TRACKERS = ("mlflow", "wandb")


def tracker_callback(tracker: str, spec: SweepSpec, uri: str | None = None):
    """Tune's own logger callback for an experiment tracker; ``uri``: MLflow's tracking URI (default
    $MLFLOW_TRACKING_URI, else the file store ./mlruns: offline), or W&B's project (default: the
    sweep's name; offline with WANDB_MODE=offline)."""
    if tracker == "mlflow":
        from ray.air.integrations.mlflow import MLflowLoggerCallback  # noqa: PLC0415
        uri = uri or os.environ.get("MLFLOW_TRACKING_URI") or f"file:{os.path.abspath('mlruns')}"
        if uri.startswith("file:"):
            # MLflow 3 keeps its file store (offline, nothing to install) behind this switch.
            os.environ.setdefault("MLFLOW_ALLOW_FILE_STORE", "true")
        return MLflowLoggerCallback(tracking_uri=uri, experiment_name=spec.name, save_artifact=False,
                                    tags={"scale": spec.scale, "spec_file": spec.spec_file})
    if tracker == "wandb":
        from ray.air.integrations.wandb import WandbLoggerCallback  # noqa: PLC0415
        # Its loggers are Ray actors, in processes a cluster may have started before this driver set
        # WANDB_MODE / WANDB_DIR: hand them over as wandb.init's own arguments.
        kw = {k: os.environ[v] for k, v in (("mode", "WANDB_MODE"), ("dir", "WANDB_DIR")) if os.environ.get(v)}
        return WandbLoggerCallback(project=uri or spec.name, group=spec.name, **kw)
    raise ValueError(f"tracker {tracker!r}; allowed: {' | '.join(TRACKERS)}")


def progress_reporter(spec: SweepSpec):
    """Tune's CLIReporter with distinct column titles (Tune's default table cuts every name to its
    last 20 characters, so the median and the seed spread all read "...test/success_rate").
    Used where RAY_AIR_NEW_OUTPUT=0 selects it (cher_sweep.run does)."""
    metric = spec.search.metric if spec.search else M.TEST_SUCCESS
    cols = {M.EPOCH: "epoch"}
    if spec.search is None:
        cols[metric] = "test success"
    else:
        cols[metric] = f"median {metric}"
        if metric in SPREAD_METRICS:
            cols[f"seed_min/{metric}"] = "seed min"
            cols[f"seed_max/{metric}"] = "seed max"
    cols[T.DIVERGED] = "diverged"
    keys = list(spec.search.space) if spec.search else sorted({k for p in spec.points for k in p})
    params = {f"point/{k}": k for k in keys}
    if spec.search is None and len(spec.seeds) > 1:
        params["seed"] = "seed"
    return tune.CLIReporter(metric_columns=cols, parameter_columns=params, max_report_frequency=10)


class NoRetryOnDeterministicError(tune.Callback):
    """Fails a trial without Tune's retries where a retry would fail the same way: its checkpoint cannot
    be read (each retry restores the same file), or its own code raised (the same config and seed raise
    again). Tune retries any exception up to max_failures and has no exception type it won't, so the
    trainable reports ``checkpoint_error`` / ``fatal_error`` before it raises, and this takes the retries
    away; a transient fault (I/O, Ray's own, a node lost) keeps them. Tune stores it with the run config,
    so a --resume keeps it."""

    def on_trial_result(self, iteration, trials, trial, result, **info):
        if result.get(T.CHECKPOINT_ERROR) or result.get(T.FATAL_ERROR):
            trial.max_failures = 0


# The name a tuner pickled before fatal errors were unretried holds: such a sweep still resumes.
NoRetryOnBadCheckpoint = NoRetryOnDeterministicError


def build_tuner(spec: SweepSpec, storage: str, max_concurrent: int | None = None,
                extra_config: Mapping[str, Any] | None = None, verbose: int | None = None,
                callbacks: list | None = None, trainable: Callable | None = None, reuse_actors: bool = True):
    """The Tuner of a sweep (see search_components); results under <storage>/<spec.name>/.

    callbacks: more Tune callbacks (tracker_callback); trainable: train_trial by default (tests
    wrap it to inject failures); reuse_actors: False starts a fresh process per trial."""
    import ray  # noqa: PLC0415
    cpus = ray.cluster_resources().get("CPU") if ray.is_initialized() else None
    components = search_components(spec, max_concurrent, cpus)
    # reuse_actors: a trial's actor runs the next trial (Tune resets its config, working directory
    # and log files) instead of a fresh process importing torch, MuJoCo and gymnasium-robotics again,
    # about 5 s per trial here against trials of 20-40 s at the laptop FetchReach budget. A learner
    # keeps nothing in module state (its generators come from its seed), so a reused actor trains
    # the same curve as a fresh one (tests/integration/test_reports.py compares runs repeated across sweeps).
    tune_config = tune.TuneConfig(**components, trial_dirname_creator=T.trial_dirname, reuse_actors=reuse_actors,
                                  max_concurrent_trials=None if spec.search else max_concurrent)
    old_output = os.environ.get("RAY_AIR_NEW_OUTPUT") == "0"
    run_config = tune.RunConfig(
        name=spec.name, storage_path=storage, stop=spec.stop or None,
        failure_config=tune.FailureConfig(max_failures=spec.max_failures),
        checkpoint_config=tune.CheckpointConfig(num_to_keep=2),
        # Trial artifacts (curves.csv, provenance.json, snapshots) live in the trial's working
        # directory and reach storage on every checkpoint and at the trial's end, from any node.
        sync_config=tune.SyncConfig(sync_artifacts=True),
        callbacks=[NoRetryOnDeterministicError(), *(callbacks or [])],
        progress_reporter=progress_reporter(spec) if old_output and verbose != 0 else None,
        verbose=verbose,
    )
    return tune.Tuner(_trainable(spec, trainable), param_space=param_space(spec, extra_config),
                      tune_config=tune_config, run_config=run_config)


def restore_tuner(spec: SweepSpec, storage: str, trainable: Callable | None = None):
    """Continue <storage>/<name>: finished trials stay (diverged ones among them), unfinished ones
    continue from their last checkpoint, errored ones are retried from theirs."""
    return tune.Tuner.restore(experiment_path(storage, spec.name), trainable=_trainable(spec, trainable),
                              resume_unfinished=True, resume_errored=True, restart_errored=False)


def can_restore(storage: str, name: str) -> bool:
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
        if metric not in m or m.get(T.DIVERGED):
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
