"""reports/decide_detached.sh: a plan trained detached from a clone, its finished trials committed as they finish.

Run on a clone of this checkout (the script commits), with a two-arm smoke plan of FetchReach: a real decide,
real Ray, real git."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]

PLAN = """\
name: t21
text: smoke
pairing: seed
alpha: 0.05
measures: [auc, final]
seeds: {start: 987000, count: 10}
arms:
  cher: {spec: search_spaces/t21_cher.yaml}
  her: {spec: search_spaces/t21_her.yaml}
checks:
  cher_vs_her: {x: cher, y: her, expect: ">", pairs_per_look: 5, max_looks: 2}
claims:
  T21: {text: "smoke", rule: cher_vs_her}
"""


def _git(repo: Path, *args: str) -> str:
    return subprocess.run(["git", *args], cwd=repo, capture_output=True, text=True, check=True).stdout


def _script(repo: Path, env: dict, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["bash", "reports/decide_detached.sh", *args], cwd=repo, env=env, capture_output=True,
                          text=True, timeout=300, check=False)


def _wait_gone(pid_file: Path, timeout: float) -> None:
    pid = int(pid_file.read_text())
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(1)
    os.kill(pid, 9)
    raise AssertionError(f"{pid_file.name}: still running after {timeout} s")


@pytest.mark.ray
@pytest.mark.slow
def test_a_detached_plan_commits_each_look_as_it_finishes_and_stops_where_it_resumes(tmp_path):
    repo, runs = tmp_path / "repo", tmp_path / "runs"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(repo)], check=True)
    for f in ("reports/decide_detached.sh", ".gitignore"):  # this tree's
        shutil.copy(ROOT / f, repo / f)
    (repo / ".venv").symlink_to(ROOT / ".venv")
    for m in ("cher", "her"):
        (repo / f"search_spaces/t21_{m}.yaml").write_text(
            f"name: t21_{m}\ndescription: smoke arm\nscale: smoke\nbase:\n  env: FetchReach-v4\n  method: {m}\n"
            "seeds: [0]\n")
    (repo / "reports/plans/t21.yaml").write_text(PLAN)
    _git(repo, "config", "user.name", "t")
    _git(repo, "config", "user.email", "t@t")
    _git(repo, "add", ".gitignore", "reports/decide_detached.sh", "reports/plans/t21.yaml", "search_spaces/t21_cher.yaml",
         "search_spaces/t21_her.yaml")
    _git(repo, "commit", "-q", "-m", "t21: the plan")
    head = _git(repo, "rev-parse", "HEAD").strip()
    env = {**os.environ, "RUNS": str(runs), "EVERY": "5"}

    r = _script(repo, env, "start", "t21", "--num-cpus", "2", "--max-looks-now", "1")
    assert r.returncode == 0, r.stderr
    assert "look 1" in r.stdout and f"trains from {runs / 'clone'} at {head[:7]}" in r.stderr, r.stdout + r.stderr
    decide = int((runs / "decide.pid").read_text())
    assert os.getpgid(decide) == decide  # decide itself, leading the group that stop signals
    _wait_gone(runs / "decide.pid", 600)
    _wait_gone(runs / "loop.pid", 300)
    assert "decide has stopped; the loop ends" in (runs / "loop.log").read_text()

    # every change the loop made is committed, each commit of its own paths only
    assert _git(repo, "status", "--porcelain") == ""
    log = _git(repo, "log", "--format=%s", f"{head}..").splitlines()
    exports = [s for s in log if s.startswith("reports/data/t21: look1, arm ") and "finished trial(s)" in s]
    assert sorted({s.split(",")[1].split()[1] for s in exports}) == ["t21_cher", "t21_her"], log
    assert any(s.startswith("t21: what the committed runs allow recorded") for s in log), log
    for c in _git(repo, "rev-list", f"{head}..").split():
        subject = _git(repo, "log", "-1", "--format=%s", c).strip()
        files = _git(repo, "show", "--name-only", "--format=", c).split()
        if subject.startswith("reports/data/t21: look1, arm "):
            arm = subject.split(",")[1].split()[1]
            assert files and all(f.startswith(f"reports/data/t21/look1/{arm}/") for f in files), (subject, files)
            # the subject counts the trials the commit adds
            added = _git(repo, "show", "--diff-filter=A", "--name-only", "--format=", c).split()
            n = sum(f.endswith("/curves.csv") for f in added)
            assert (f"— {n} finished trial(s)" in subject) if n else ("no trial finished" in subject), (subject, added)
    # the README is regenerated (≈ 40 CPU-s taken from the trials) only in a round after a commit, and in the first
    regenerated = (runs / "loop.log").read_text().count("wrote: reports/README.md")
    export_commits = sum(s.startswith("reports/data/t21: look1, arm ") for s in log)
    assert 1 <= regenerated <= export_commits + 1, (regenerated, log)
    committed = _git(repo, "ls-files", "reports/data/t21").split()
    assert sum(f.endswith("/curves.csv") for f in committed) == 10
    assert not [f for f in committed if "checkpoint" in f or f.endswith(".pt")]
    looks = json.loads((repo / "reports/data/t21/looks.json").read_text())
    assert [lk["look"] for lk in looks["looks"]] == [1]
    # the clone trained and stayed at the commit it was made at
    assert _git(runs / "clone", "rev-parse", "HEAD").strip() == head

    # again, and stopped mid-look: decide's runs stop where they resume, the loop commits what finished and ends
    r = _script(repo, env, "start", "t21", "--num-cpus", "2")
    assert r.returncode == 0 and "look 2" in r.stdout, r.stdout + r.stderr
    again = _script(repo, env, "start", "t21")
    assert again.returncode == 2 and again.stderr.startswith("error: decide_detached.sh: start: a decide already runs")
    end = time.monotonic() + 300
    while "look 2: " not in (runs / "decide.log").read_text() and time.monotonic() < end:
        time.sleep(1)
    r = _script(repo, env, "stop")
    assert r.returncode == 0, r.stderr
    status = _script(repo, env, "status").stdout
    assert "decide: not running" in status and "loop: not running" in status, status
    assert _git(repo, "status", "--porcelain") == ""
    assert _script(repo, env, "stop").returncode == 2
