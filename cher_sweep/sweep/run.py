"""python -m cher_sweep.run SPEC.yaml — run a sweep with Ray Tune.

Starts a local Ray on loopback (all CPUs, one per trial) unless --address / RAY_ADDRESS
names a cluster, validates the spec, runs every trial with Tune's progress table, stores
results under <storage>/<name>/ and ends with where they are and a comparison table (and, after
a search, a follow-up spec for its best configuration on held-out seeds). --tracker mlflow|wandb
also logs to an experiment tracker through Tune's logger callbacks.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import logging
import os
import shlex
import signal
import subprocess
import sys
import tempfile
from dataclasses import dataclass

from ..schema import ConfigError
from .spec import SpecError, SweepSpec, load_spec
from ..uri import has_credentials, join, redact
from ..cli import ArgumentParser

# 128 + SIGINT: what a shell reports for a command stopped by Ctrl-C.
EXIT_INTERRUPTED = 130


def _parser() -> argparse.ArgumentParser:
    p = ArgumentParser(prog="python -m cher_sweep.run",
                                description=__doc__.splitlines()[0])
    p.add_argument("spec", help="a sweep spec, e.g. search_spaces/lambda0.yaml")
    p.add_argument("--scale", help="paper | laptop | smoke (budget presets; default: the spec's scale)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a training-config key in every trial, dotted (e.g. cher.lambda0=0.1); "
                        "value parsed as YAML; validated like the file")
    p.add_argument("--seeds", default=None, metavar="N|A,B,…",
                   help="train these seeds instead of the spec's `seeds`: a count N (seeds 0..N-1) or a comma list "
                        "(one seed: '7,')")
    p.add_argument("--storage", default=None,
                   help="results root: a local path (default ./results, made absolute) or a URI Tune "
                        "accepts (s3://…, gs://…, file://…)")
    p.add_argument("--address", default=None,
                   help="join this Ray cluster (e.g. auto, or ray://head:10001); default: $RAY_ADDRESS, "
                        "else a local Ray on 127.0.0.1")
    p.add_argument("--resume", action="store_true",
                   help="continue <storage>/<name>: finished trials stay, unfinished ones continue from "
                        "their last checkpoint, errored ones are retried")
    p.add_argument("--overwrite", action="store_true", help="delete an existing <storage>/<name> and start again")
    p.add_argument("--dry-run", action="store_true",
                   help="list the trials, total env and gradient steps, and a core-hours estimate; start nothing")
    p.add_argument("--max-concurrent", type=int, default=None, metavar="N", help="at most N trials at once")
    p.add_argument("--verbose", type=int, default=None, choices=(0, 1, 2, 3),
                   help="Tune's own output instead of the one-line progress: 0 silent, 1 its status table, "
                        "2 + each result, 3 + details")
    p.add_argument("--num-cpus", type=int, default=None, help="CPUs of the local Ray (default: all)")
    p.add_argument("--fresh-actors", action="store_true",
                   help="start a new process for every trial (by default a finished trial's process runs the next)")
    p.add_argument("--tracker", choices=("mlflow", "wandb"), default=None,
                   help="also log every trial to MLflow or Weights & Biases, through Tune's logger callbacks")
    p.add_argument("--tracker-uri", default=None, metavar="URI",
                   help="MLflow: the tracking URI (default: $MLFLOW_TRACKING_URI, else ./mlruns); "
                        "W&B: the project (default: the sweep's name; WANDB_MODE=offline works offline)")
    return p


def parse_seeds(text: str | None) -> int | list[int] | None:
    """--seeds: "20" → 20 (seeds 0..19), "3,4,5" → [3, 4, 5], "7," → [7] (a comma makes a list, so
    one seed other than 0 can be named); the spec's own checks then apply."""
    if text is None:
        return None
    try:
        parts = [int(x) for x in (text[:-1] if text.endswith(",") and text.count(",") == 1 else text).split(",")]
    except ValueError:
        raise ConfigError("--seeds", text, "allowed: a count ≥ 1 (seeds 0..N-1) or a comma list of distinct "
                          "integers ≥ 0", source="command line") from None
    return parts[0] if len(parts) == 1 and "," not in text else parts


def resume_command(a: argparse.Namespace) -> str:
    """The shell line that continues this sweep (a --storage URI with its credentials redacted)."""
    cmd = ["python", "-m", "cher_sweep.run", a.spec, "--resume"]
    if a.storage:
        cmd += ["--storage", redact(a.storage)]
    if a.address:
        cmd += ["--address", a.address]
    return shlex.join(cmd)


class _TuneResumeWords(logging.Filter):
    """Tune's own words on a sweep it stopped: its ``Tuner.restore(path=…, trainable=…)`` hint (this command
    prints its own ``continue with: … --resume``), and its warning for trials that had not started (they
    have no metrics yet, by design). Every other record of those loggers passes."""

    DROPPED = ("Experiment has been interrupted", "Failed to fetch metrics")
    LOGGERS = ("ray.tune.tune", "ray.tune.analysis.experiment_analysis")

    def filter(self, record: logging.LogRecord) -> bool:
        return not record.getMessage().startswith(self.DROPPED)


class SigintWatch:
    """``seen``: whether a SIGINT arrived inside the block. Tune's own handler takes a first Ctrl-C:
    it saves the experiment state, marks the running trials terminated and returns as if done (its
    state file still lists them as running, so --resume continues them). So the driver watches
    Python's signal wakeup fd, which every handled signal reaches, whoever's handler runs."""

    def __enter__(self) -> "SigintWatch":
        self.seen = False
        self._r, self._w = os.pipe()
        os.set_blocking(self._r, False)
        os.set_blocking(self._w, False)
        try:
            self._old = signal.set_wakeup_fd(self._w, warn_on_full_buffer=False)
        except ValueError:  # not the main thread: nothing to watch (nor does Tune catch SIGINT there)
            self._old = None
        return self

    def __exit__(self, *exc) -> None:
        if self._old is not None:
            signal.set_wakeup_fd(self._old)
        try:
            while data := os.read(self._r, 4096):
                self.seen = self.seen or signal.SIGINT in data
        except BlockingIOError:
            pass
        os.close(self._r)
        os.close(self._w)


def _init_ray(address: str | None, num_cpus: int | None) -> bool:
    """Connect to / start Ray. Returns whether we started it (and so shut it down)."""
    import ray  # noqa: PLC0415
    if ray.is_initialized():
        return False
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address:
        ray.init(address=address, include_dashboard=False, log_to_driver=True, logging_level=logging.WARNING)
        return True
    ray.init(num_cpus=num_cpus, include_dashboard=False, log_to_driver=True, logging_level=logging.WARNING)
    return True


LOOPBACK_VAR = "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"
_LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1", "[::1]")


def is_loopback_address(address: str) -> bool:
    """Whether a Ray address (host:port, ray://host:port, gcs://…) names this machine's loopback.
    "auto" does not: it is whatever cluster `ray start` left here, normally a real one."""
    rest = address.split("://", 1)[-1]
    host = rest.rsplit(":", 1)[0] if rest.count(":") == 1 or rest.startswith("[") else rest
    return host in _LOOPBACK_HOSTS


def _loopback_if_local(address: str | None) -> None:
    """Keep Ray on 127.0.0.1 for a local Ray and a loopback cluster (by default Ray listens on, and
    advertises, the machine's interface address). Ray reads the variable once, at import, so this
    runs before anything imports ray. Never for a remote cluster, where the driver must advertise
    an address the cluster can reach: there a value set by hand gets a warning."""
    address = address or os.environ.get("RAY_ADDRESS") or None
    if address is None or is_loopback_address(address):
        if "ray" in sys.modules and os.environ.get(LOOPBACK_VAR) != "0":
            # Too late for this process: Ray has read the variable already (main() from a caller that imported ray).
            print(f"warning: Ray was imported before {LOOPBACK_VAR}=0 was set, so a local Ray started here "
                  "listens on all interfaces, not only 127.0.0.1", file=sys.stderr)
        os.environ.setdefault(LOOPBACK_VAR, "0")
    elif os.environ.get(LOOPBACK_VAR) == "0":
        print(f"warning: {LOOPBACK_VAR}=0 is set, so this driver advertises 127.0.0.1 to the cluster at "
              f"{address}, which its nodes cannot reach; unset it for a remote cluster", file=sys.stderr)


def comparison_table(exp: str, metric: str) -> str | None:
    """The sweep's tables from `python -m analysis` (a subprocess: nothing imports analysis), or
    None when it is unavailable or fails; its files go to a temporary folder (`make tables` keeps them)."""
    if importlib.util.find_spec("analysis") is None:
        return None
    with tempfile.TemporaryDirectory() as out:
        try:
            r = subprocess.run([sys.executable, "-m", "analysis", exp, "--tables-only", "--format", "md",
                                "--metric", metric, "--out", out], capture_output=True, text=True, timeout=600)
        except (OSError, subprocess.SubprocessError):
            return None
    if r.returncode != 0 or not r.stdout.strip():
        return None
    # Analysis' warnings are worth showing; its "wrote: <tmp>" names a folder that is gone by now.
    warnings = [line for line in r.stderr.strip().splitlines() if not line.startswith("wrote: ")]
    if warnings:
        print("\n".join(warnings), file=sys.stderr)
    return r.stdout.rstrip()


def main(argv: list[str] | None = None) -> int:
    a = _parser().parse_args(argv)
    _set_environment(a)
    # The sweep folder's lock (cher_sweep.sweep.driver_lock), once taken, is held until main returns.
    with contextlib.ExitStack() as held:
        try:  # every flag is checked before anything is deleted or written
            spec = _spec(a)
            _check_offline_flags(a)
            if a.dry_run:
                return _dry_run(spec)
            folder = _folder(a, spec)
            _check_run_flags(a, spec, folder)
            callbacks = _tracker_callbacks(a, spec)
            _take_folder(a, folder, held)
        except _Refused as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        try:
            fitted = _fit(a, spec, folder, callbacks)
        except _Refused as e:
            print(f"error: {e}", file=sys.stderr)
            return 2
        return EXIT_INTERRUPTED if fitted is None else _close(a, spec, folder, *fitted)


class _Refused(Exception):
    """A run refused before anything starts: main prints "error: <message>" (one line) and exits 2."""


@dataclass(frozen=True)
class _Folder:
    """Where a sweep's results go: the storage root, <storage>/<name> (exp), and exp as it may be shown."""

    storage: str
    exp: str
    shown: str  # credentials redacted


def _set_environment(a: argparse.Namespace) -> None:
    """What Ray and Tune read from the environment, set before anything imports them."""
    _loopback_if_local(a.address)
    # Tune forces an experiment snapshot whenever a trial has made num_to_keep checkpoints (that keeps
    # a resume exact), and with one checkpoint per short epoch it warns about it every few seconds.
    # Here that is by design, so the warning only buries the progress table.
    os.environ.setdefault("TUNE_WARN_EXCESSIVE_EXPERIMENT_CHECKPOINT_SYNC_THRESHOLD_S", "0")
    # Tune's CLIReporter, whose columns we can title (cher_sweep.sweep.tuner.progress_reporter).
    os.environ.setdefault("RAY_AIR_NEW_OUTPUT", "0")


def _spec(a: argparse.Namespace) -> SweepSpec:
    """The validated spec with --scale, --set and --seeds applied, and the numeric flags checked; prints its notes."""
    try:
        spec = load_spec(a.spec, scale=a.scale, sets=a.set, seeds=parse_seeds(a.seeds))
        if a.max_concurrent is not None and a.max_concurrent < 1:
            raise ConfigError("--max-concurrent", a.max_concurrent, "allowed: an integer ≥ 1", source="command line")
        if a.num_cpus is not None and a.num_cpus < 1:
            raise ConfigError("--num-cpus", a.num_cpus, "allowed: an integer ≥ 1", source="command line")
    except (ConfigError, SpecError) as e:
        raise _Refused(str(e)) from None
    for w in spec.warnings:
        print(w, file=sys.stderr)
    if spec.merged:
        print(f"note: {spec.merged} grid point(s) merged into an earlier one with the same training config "
              f"(e.g. another method's cher.* keys): {len(spec.points)} configurations", file=sys.stderr)
    return spec


def _check_offline_flags(a: argparse.Namespace) -> None:
    """The flags checked without the network or Ray, for a run and for --dry-run alike (a dry run should not
    price a command the run would refuse): --resume with --overwrite, --tracker, a local --storage."""
    from . import storage as S  # noqa: PLC0415
    if a.resume and a.overwrite:
        raise _Refused("--resume and --overwrite exclude each other")
    if a.tracker and importlib.util.find_spec(a.tracker) is None:
        hint = "pip install -e '.[tracking]'" if a.tracker == "mlflow" else "pip install wandb"
        raise _Refused(f"command line: --tracker: got {a.tracker!r}; allowed: an installed tracker ({hint})")
    try:
        S.check_local_storage(S.resolve_storage(a.storage))
    except S.BadStorage as e:
        raise _Refused(str(e)) from None


def _dry_run(spec: SweepSpec) -> int:
    from . import plan as P  # noqa: PLC0415
    budgets, notes = P.plan(spec)
    print(P.format_plan(spec, budgets, notes))
    return 0


def _folder(a: argparse.Namespace, spec: SweepSpec) -> _Folder:
    """--storage resolved to the sweep's folder; warns about credentials written into a storage URI."""
    from . import storage as S  # noqa: PLC0415
    storage = S.resolve_storage(a.storage)
    try:
        S.check_storage(storage)  # before Ray or Tune parse it, whose errors quote the URI whole
    except S.BadStorage as e:
        raise _Refused(str(e)) from None
    exp = S.experiment_path(storage, spec.name)
    if has_credentials(storage):
        # Tune opens the storage from the URI itself, on every node, and writes it into its state
        # files: only the console and our own files can leave the credentials out.
        print(f"warning: --storage {redact(storage)}: credentials in a storage URI are written into Tune's "
              "state files there (tuner.pkl, basic-variant-state-*.json, experiment_state-*.json); put them "
              "in the environment (AWS_ACCESS_KEY_ID, AWS_SECRET_ACCESS_KEY) or ~/.aws/credentials instead",
              file=sys.stderr)
    return _Folder(storage, exp, redact(exp))


def _check_run_flags(a: argparse.Namespace, spec: SweepSpec, folder: _Folder) -> None:
    """What only a run checks (not --dry-run): that --resume has a sweep to continue."""
    from . import tuner as TU  # noqa: PLC0415
    if a.resume:
        if not TU.can_restore(folder.storage, spec.name):
            raise _Refused(f"{folder.shown}: nothing to resume (no Tune experiment there)")
        ignored = [flag for flag, given in (("--set", a.set), ("--scale", a.scale), ("--seeds", a.seeds),
                                             ("--max-concurrent", a.max_concurrent is not None),
                                             ("--fresh-actors", a.fresh_actors)) if given]
        if ignored:
            # Tune restores its TuneConfig and searcher with the run: a trial limit set at the start stays.
            print(f"note: --resume continues the stored configuration, trial limit and actor reuse; "
                  f"{'/'.join(ignored)} ignored", file=sys.stderr)


def _tracker_callbacks(a: argparse.Namespace, spec: SweepSpec) -> list:
    from . import tuner as TU  # noqa: PLC0415
    return [TU.tracker_callback(a.tracker, spec, a.tracker_uri)] if a.tracker else []


def _take_folder(a: argparse.Namespace, folder: _Folder, held: contextlib.ExitStack) -> None:
    """Lock the sweep folder (into ``held``) and, for a new run, make it ready: before Ray starts, so a
    second driver is refused at once."""
    from . import driver_lock as DL  # noqa: PLC0415
    from . import storage as S  # noqa: PLC0415
    try:
        if not a.resume:
            S.refuse_foreign(folder.exp, overwrite=a.overwrite)  # before the lock writes into a folder that is no sweep's
        held.enter_context(DL.acquire(folder.exp))
        if not a.resume:
            # checked again, now that no other driver changes it; --overwrite empties it only once Ray has
            # answered (_fit): a cluster that never answers leaves the old sweep whole
            S.check_new(folder.exp, overwrite=a.overwrite)
    except (S.FolderRefused, DL.LockHeld) as e:
        raise _Refused(redact(str(e))) from None
    except OSError as e:
        raise _Refused(f"{folder.shown}: cannot prepare the sweep folder: "
                       f"{str(e).splitlines()[0] if str(e) else e!r}") from None


def _tuner(a: argparse.Namespace, spec: SweepSpec, folder: _Folder, callbacks: list):
    """The stored tuner (--resume), or a new one, after sweep.json is written."""
    from . import storage as S  # noqa: PLC0415
    from . import tuner as TU  # noqa: PLC0415
    if a.resume:
        return TU.restore_tuner(spec, folder.storage)
    S.write_sweep_json(spec, folder.storage)
    if a.verbose is None:  # the one-line progress (cher_sweep.sweep.progress) instead of Tune's status block
        from . import plan as P  # noqa: PLC0415
        from .progress import Progress  # noqa: PLC0415
        budgets, _ = P.plan(spec, measure=False)
        callbacks = [*callbacks, Progress(len(budgets), sum(b.epochs for b in budgets))]
    return TU.build_tuner(spec, folder.storage, max_concurrent=a.max_concurrent,
                          verbose=0 if a.verbose is None else a.verbose, callbacks=callbacks,
                          reuse_actors=not a.fresh_actors)


def _fit(a: argparse.Namespace, spec: SweepSpec, folder: _Folder, callbacks: list):
    """Run the sweep on Ray (started here unless one is running). Returns (results, whether a Ctrl-C
    arrived), or None after a second Ctrl-C (its message printed)."""
    from . import storage as S  # noqa: PLC0415
    try:
        started = _init_ray(a.address, a.num_cpus)
    except KeyboardInterrupt:  # a Ctrl-C while Ray starts: nothing of the sweep ran yet
        import ray  # noqa: PLC0415
        ray.shutdown()
        print(f"\ninterrupted while Ray started, before anything of {folder.shown} ran: run the same command "
              "again", file=sys.stderr)
        return None
    except (ConnectionError, TimeoutError) as e:  # a cluster address that does not answer
        raise _Refused(f"--address {a.address or os.environ.get('RAY_ADDRESS')}: Ray did not answer "
                       f"({redact(str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__)}); "
                       f"{folder.shown} is as it was") from None
    if not a.resume:
        try:
            S.prepare_new(folder.exp, overwrite=a.overwrite)  # Ray answered: now --overwrite may empty the sweep
        except (S.FolderRefused, OSError) as e:
            if started:
                import ray  # noqa: PLC0415
                ray.shutdown()
            raise _Refused(redact(str(e).splitlines()[0] if str(e) else repr(e))) from None
    words = _TuneResumeWords()
    try:
        tuner = _tuner(a, spec, folder, callbacks)
        print(f"results: {folder.shown}", file=sys.stderr, flush=True)
        for name in _TuneResumeWords.LOGGERS:
            logging.getLogger(name).addFilter(words)
        with SigintWatch() as sigint:
            results = tuner.fit()
    except KeyboardInterrupt:  # a second Ctrl-C: Tune skipped its last state snapshot; the one before stands
        print(f"\ninterrupted: {folder.shown}\ncontinue with: {resume_command(a)}", file=sys.stderr)
        return None
    finally:
        for name in _TuneResumeWords.LOGGERS:
            logging.getLogger(name).removeFilter(words)
        if started:
            import ray  # noqa: PLC0415
            ray.shutdown()
    return results, sigint.seen


def _close(a: argparse.Namespace, spec: SweepSpec, folder: _Folder, results, interrupted: bool) -> int:
    """The closing table, where the results are, what went wrong; the exit status."""
    from . import tuner as TU  # noqa: PLC0415
    metric = spec.search.metric if spec.search else "test/success_rate"
    if interrupted:
        print("\n" + TU.summary(results, metric))
        print(f"\ninterrupted: {folder.shown}\ncontinue with: {resume_command(a)}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print()
    print(comparison_table(folder.exp, metric) or TU.summary(results, metric))
    print(f"\nresults: {folder.shown}")
    errors = [r for r in results if r.error is not None]
    _report_unfinished(a, spec, results)
    if spec.search is not None and not errors:
        _write_heldout(spec, results, folder.exp)
    for r in errors:
        print(f"error: trial {r.path}: {str(r.error).strip().splitlines()[-1]}", file=sys.stderr)
    return 1 if errors else 0


def _report_unfinished(a: argparse.Namespace, spec: SweepSpec, results) -> None:
    """The trials that stopped early without an error: diverged ones, and grid trials short of their epochs."""
    diverged = [r for r in results if r.error is None and (r.metrics or {}).get("diverged")]
    for r in diverged:
        m = r.metrics
        print(f"diverged: trial {r.path}: seed {m.get('diverged_seed')}, epoch {m.get('epoch')}: "
              f"{m.get('diverged_reason')} (stopped; not retried)", file=sys.stderr)
    # Grid trials end at their planned epoch unless a stop criterion ends them (search: pruning does).
    unfinished = [] if (spec.search or spec.stop) else [
        r for r in results if r.error is None and r not in diverged
        and (r.metrics or {}).get("epoch", 0) < (r.metrics or {}).get("epochs_planned", 1)]
    if unfinished:
        print(f"{len(unfinished)} trial(s) did not finish; continue with: {resume_command(a)}")


def _write_heldout(spec, results, exp: str) -> None:
    """After a search: its best suggestion vs the defaults on held-out seeds, as a spec to run next."""
    import yaml  # noqa: PLC0415

    from . import storage as S  # noqa: PLC0415
    from .spec import heldout_spec  # noqa: PLC0415
    s = spec.search
    try:
        best = results.get_best_result(s.metric, s.mode, scope="last", filter_nan_and_inf=True)
    except RuntimeError:
        return  # no trial reported a finite objective
    follow = heldout_spec(spec, best.config["point"])
    path = join(exp, "heldout.yaml")
    S.write_text(path, yaml.safe_dump(follow, sort_keys=False))
    print(f"best: {', '.join(f'{k}={v}' for k, v in best.config['point'].items())} "
          f"({s.metric} {best.metrics.get(s.metric)})\nheld-out check (best vs defaults, seeds {follow['seeds']}): "
          f"python -m cher_sweep.run {shlex.quote(redact(path))}")


if __name__ == "__main__":
    sys.exit(main())
