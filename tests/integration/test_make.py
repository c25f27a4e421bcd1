"""`make ablation`, as a user runs it: priced without training, and refused where it cannot learn."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _make(*args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run(["make", "--no-print-directory", *args], cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, check=False)


@pytest.mark.slow
def test_the_ablations_dry_run_prices_every_spec_with_a_total_and_trains_nothing(tmp_path):
    storage, out = tmp_path / "results", tmp_path / "analysis"
    r = _make("ablation", "ARGS=--dry-run", f"STORAGE={storage}", f"OUT={out}")
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    for spec in ("fetchreach_lambda0", "fetchreach_fixed_lambda", "fetchreach_eta"):
        assert f"sweep {spec} (laptop scale):" in r.stdout
    assert "all 3 ablations: ≈ " in r.stdout and " core-hours by their --dry-runs" in r.stdout
    assert not storage.exists() and not out.exists()  # nothing trained, nothing analysed


def test_the_four_hand_task_ablations_are_refused_below_paper_scale():
    r = _make("ablation", "ENVS=cluster", timeout=120)
    assert r.returncode != 0
    assert "error: make ablation ENVS=cluster: SCALE=laptop; allowed: SCALE=paper" in r.stdout + r.stderr
