"""A CI-made smoke sweep folder loaded end to end: cher_sweep.run writes it, analysis reads it.

Marked ray and slow (it runs a real, seconds-long sweep on a local Ray). Skipped until the sweep
layer (cher_sweep/sweep/run.py, search_spaces/smoke.yaml) is in the tree.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "search_spaces" / "smoke.yaml"

pytestmark = [pytest.mark.ray, pytest.mark.slow]


@pytest.mark.timeout(300)
def test_smoke_sweep_loads_end_to_end(tmp_path, capsys):
    if not SPEC.exists() or not (ROOT / "cher_sweep" / "run.py").exists():
        pytest.skip("sweep layer not landed yet (cher_sweep/sweep/run.py, search_spaces/smoke.yaml)")
    storage = tmp_path / "results"
    env = dict(os.environ, RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER="0")
    r = subprocess.run([sys.executable, "-m", "cher_sweep.run", str(SPEC), "--scale", "smoke", "--storage", str(storage)],
                       cwd=ROOT, capture_output=True, text=True, timeout=280, env=env)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    sweeps = [p for p in storage.iterdir() if p.is_dir()]
    assert len(sweeps) == 1, sweeps

    from analysis import load_sweeps
    from analysis.__main__ import main
    from analysis.load import PROVENANCE_COLUMNS, run_progress
    from cher_sweep import metrics as M

    res = load_sweeps(sweeps[0])
    df = res.frame
    assert len(df) and set(PROVENANCE_COLUMNS) <= set(df.columns)
    assert df[M.TEST_SUCCESS].between(0, 1).all() and df[M.ENV_STEPS].gt(0).all()
    assert (df["scale"] == "smoke").all()
    prog = run_progress(df)
    assert prog["finished"].all(), prog
    # Every run has each epoch exactly once.
    assert not df.duplicated(["trial_dir", "seed", M.EPOCH]).any()
    s = res.sweeps[0]
    assert s.meta.get("name") == s.name and s.versions.get("torch")

    out = tmp_path / "reports"
    assert main([str(sweeps[0]), "--out", str(out), "--report", "--bootstrap", "200"]) == 0
    assert "| env | method |" in capsys.readouterr().out
    d = out / s.name
    for f in ("main.md", "main.csv", "main.tex", "curves.png", "curves.pdf"):
        assert (d / f).stat().st_size > 0, f
    assert (out / "report.md").read_text().count("![") >= 1
