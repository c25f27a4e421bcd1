"""The one-line progress of a sweep: what it counts, its time left, and how it prints where."""

from __future__ import annotations

import io
import pickle
from dataclasses import dataclass, field

from cher_sweep.sweep import progress as PR


@dataclass
class Trial:  # what Tune hands a callback of each trial: its status and its last result
    status: str
    last_result: dict = field(default_factory=dict)


def test_durations_read_at_a_glance():
    assert [PR.duration(s) for s in (0, 42.4, 61, 3599, 3600, 7500)] == ["0s", "42s", "1m01s", "59m59s", "1h00m",
                                                                         "2h05m"]


def test_the_time_left_comes_from_this_sessions_rate():
    # 40 epochs trained in 100 s this session; 300 − 140 left at that rate: 400 s
    text = PR.line(3, 2, 30, 140, 300, 100.0, 40)
    assert text == "trials 3/30 done, 2 running · epochs 140/300 · 1m40s elapsed · ≈ 6m40s left"
    assert PR.line(0, 1, 30, 1, 300, 5.0, 0).endswith("≈ ? left")  # no rate yet
    assert PR.line(30, 0, 30, 300, 300, 9.0, 300).endswith("≈ 0s left")
    assert PR.line(1, 0, 4, 5, 10, 1.0, 5, bar=10).startswith("[#####.....] trials 1/4")
    # Ray's start-up (the first 60 s here) counts as elapsed, not in the rate: 5 epochs in 10 s, 5 left
    assert PR.line(1, 0, 2, 5, 10, 70.0, 5, rate_s=10.0).endswith("1m10s elapsed · ≈ 10s left")


def test_a_log_gets_plain_lines_at_most_every_interval_and_one_at_each_trials_end():
    out = io.StringIO()
    p = PR.Progress(trials=2, total_epochs=4, interval=3600, out=out)
    trials = [Trial("RUNNING", {"epoch": 1}), Trial("PENDING")]
    p.on_trial_result(0, trials, trials[0], {})
    p.on_trial_result(1, trials, trials[0], {})  # within the interval: nothing
    trials[0] = Trial("TERMINATED", {"epoch": 2})
    p.on_trial_complete(2, trials, trials[0])
    lines = out.getvalue().splitlines()
    assert len(lines) == 2 and "\r" not in out.getvalue()
    assert lines[0].startswith("trials 0/2 done, 1 running · epochs 1/4")
    assert lines[1].startswith("trials 1/2 done, 0 running · epochs 2/4")


def test_a_resumed_sweep_counts_the_epochs_it_had_but_not_in_its_rate():
    out = io.StringIO()
    p = PR.Progress(trials=2, total_epochs=20, interval=0, out=out)
    trials = [Trial("TERMINATED", {"epoch": 10}), Trial("RUNNING", {"epoch": 5})]
    p.on_trial_result(0, trials, trials[1], {})
    assert "epochs 15/20" in out.getvalue() and out.getvalue().strip().endswith("≈ ? left")


def test_tune_can_pickle_it_with_the_tuner_and_a_restored_one_starts_its_clock_anew():
    p = PR.Progress(trials=3, total_epochs=30, out=io.StringIO())
    p.on_trial_result(0, [Trial("RUNNING", {"epoch": 1})], None, {})
    q = pickle.loads(pickle.dumps(p))
    assert (q.trials, q.total_epochs, q.out, q._t1, q._start_epochs) == (3, 30, None, None, 0)
