"""A sweep's progress in one line per report: trials and epochs done of the total, elapsed, time left.

Tune's own status block (every ~10 s: each trial's row, and a logdir in Ray's temporary session folder,
which is not where results go) stays behind ``--verbose N``. By default the driver prints, at most every
``interval`` seconds, one line:

    trials 3/30 done, 2 running · epochs 41/300 · 5m10s elapsed · ≈ 32m left

the time left from the rate of epochs measured in this session (a resumed sweep counts the epochs its
trials had, but its rate from what it trains now). Where the output is a terminal the line rewrites
itself in place, with a bar; in a log it is a plain line.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

from ray import tune

DONE = ("TERMINATED", "ERROR")


def duration(s: float) -> str:
    """Seconds as "42s", "5m10s", "2h05m"."""
    s = max(0, int(round(s)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{(s % 3600) // 60:02d}m"


def line(done: int, running: int, trials: int, epochs: int, total_epochs: int, elapsed: float,
         epochs_now: int, bar: int = 0, rate_s: float | None = None) -> str:
    """The progress line. ``epochs_now``: the epochs trained in this session, in ``rate_s`` seconds
    (default: ``elapsed``), the measured rate; ``bar``: the width of a bar in front (0: none)."""
    rate_s = elapsed if rate_s is None else rate_s
    left = "?" if epochs_now <= 0 or rate_s <= 0 else duration(rate_s / epochs_now * max(0, total_epochs - epochs))
    text = (f"trials {done}/{trials} done, {running} running · epochs {epochs}/{total_epochs} · "
            f"{duration(elapsed)} elapsed · ≈ {left} left")
    if bar:
        k = 0 if total_epochs <= 0 else min(bar, round(bar * epochs / total_epochs))
        text = f"[{'#' * k}{'.' * (bar - k)}] {text}"
    return text


class Progress(tune.Callback):
    """Prints ``line`` on the driver as trials report, at most every ``interval`` seconds, and at the end."""

    def __init__(self, trials: int, total_epochs: int, interval: float = 10.0, out: TextIO | None = None):
        self.trials, self.total_epochs, self.interval = trials, total_epochs, interval
        self.out = out
        self._reset()

    def _reset(self) -> None:
        self._t0 = time.monotonic()  # the sweep's start (setup): what "elapsed" counts from
        self._t1: float | None = None  # the first report: the rate counts from it, Ray's start-up aside
        self._start_epochs = 0
        self._last = -float("inf")

    def __getstate__(self):  # Tune pickles its callbacks with the tuner: the stream and the clock stay here
        return {"trials": self.trials, "total_epochs": self.total_epochs, "interval": self.interval}

    def __setstate__(self, state):
        self.__dict__.update(state)
        self.out = None
        self._reset()

    def setup(self, **info) -> None:
        self._reset()

    def _stream(self) -> TextIO:
        return self.out or sys.stderr

    def _show(self, trials, force: bool = False) -> None:
        now = time.monotonic()
        if self._t1 is not None and not force and now - self._last < self.interval:
            return  # between lines: nothing to count (this runs on every result of every trial)
        epochs = sum(int((t.last_result or {}).get("epoch") or 0) for t in trials)
        if self._t1 is None:
            self._t1, self._start_epochs = now, epochs
        self._last = now
        done = sum(t.status in DONE for t in trials)
        running = sum(t.status == "RUNNING" for t in trials)
        out = self._stream()
        tty = hasattr(out, "isatty") and out.isatty()
        text = line(done, running, self.trials, epochs, self.total_epochs, now - self._t0,
                    epochs - self._start_epochs, bar=20 if tty else 0, rate_s=now - self._t1)
        out.write(f"\r{text}\033[K" if tty else text + "\n")
        out.flush()

    def on_trial_result(self, iteration, trials, trial, result, **info) -> None:
        self._show(trials)

    def on_trial_complete(self, iteration, trials, trial, **info) -> None:
        self._show(trials, force=True)

    def on_trial_error(self, iteration, trials, trial, **info) -> None:
        self._show(trials, force=True)

    def on_experiment_end(self, trials, **info) -> None:
        self._show(trials, force=True)
        out = self._stream()
        if hasattr(out, "isatty") and out.isatty():
            out.write("\n")
