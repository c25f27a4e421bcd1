"""Tables, figures, the report and the CLI, on synthetic sweeps written to tmp_path."""


import re
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest

from analysis import load_sweeps
from analysis.__main__ import main
from analysis.curves import config_curves
from analysis.load import load_snapshot, snapshot_files
from analysis.plots import fig_ablation, fig_curves, fig_selection, project_2d
from analysis.render import to_latex, to_markdown
from analysis.synthetic import TrialSpec, make_sweep, paper_like
from analysis.tables import summarize

ENVS = ("FetchReach-v4", "HandReach-v3", "HandManipulateEggFull-v1")


@pytest.fixture
def fetch(tmp_path):
    return make_sweep(tmp_path / "results", "fetchreach", paper_like(), epochs=10, snapshot_epochs=(1, 10))


@pytest.fixture
def lam(tmp_path):
    trials = [TrialSpec(env=e, method="cher", seeds=(s,), cher={"lambda0": v})
              for e in ENVS[1:] for v in (0.0, 0.5, 1.0, 2.0) for s in range(5)]
    return make_sweep(tmp_path / "results", "lambda0", trials + paper_like(ENVS[1:], ("her",)), epochs=6)


def test_markdown_and_latex_mark_the_best(fetch):
    s = summarize(config_curves(load_sweeps(fetch).frame))
    md = to_markdown(s)
    assert md.splitlines()[0].startswith("| env | method | final median (IQR) | best median (epoch) | AUC of median")
    assert len(md.strip().splitlines()) == 2 + 4
    best = s[s["best"]]
    assert len(best) >= 1 and f"**{best['final_median'].iloc[0]:.2f}**" in md
    ddpg = md.splitlines()[2]
    assert ddpg.startswith("| FetchReach-v4 | DDPG |") and "**" not in ddpg and "| — | — |" in ddpg
    tex = to_latex(s)
    assert r"\toprule" in tex and r"\textbf{" in tex and "HEREBP" in tex and "_" not in tex.replace(r"\_", "")


def test_cli_writes_tables_figures_and_report(fetch, lam, tmp_path, capsys):
    out = tmp_path / "reports"
    assert main([str(fetch), str(lam), "--out", str(out), "--report"]) == 0
    printed = capsys.readouterr()
    assert "## fetchreach" in printed.out and "| FetchReach-v4 | CHER |" in printed.out
    assert "cannot separate" in printed.out or "beats" in printed.out
    for name in ("fetchreach", "lambda0"):
        for f in ("main.md", "main.csv", "main.tex", "stats.md", "iqm.csv", "comparisons.csv",
                  "curves.png", "curves.pdf"):
            assert (out / name / f).stat().st_size > 0, (name, f)
    assert (out / "lambda0" / "ablation.png").stat().st_size > 0 and (out / "lambda0" / "ablation.tex").exists()
    assert not (out / "fetchreach" / "ablation.png").exists()
    assert (out / "fetchreach" / "selection_FetchReach.png").stat().st_size > 0
    abl = pd.read_csv(out / "lambda0" / "ablation.csv")
    assert sorted(abl["lambda0"].dropna().unique()) == [0.0, 0.5, 1.0, 2.0] and set(abl["method"]) == {"her", "cher"}
    main_csv = pd.read_csv(out / "fetchreach" / "main.csv")
    assert {"final_median", "final_q25", "final_q75", "best_median", "auc_of_median", "epochs_to_0.5", "epochs_to_0.9",
            "n_seeds", "best"} <= set(main_csv.columns)
    report = (out / "report.md").read_text()
    assert "## fetchreach" in report and "## lambda0" in report and "scale: **laptop**" in report
    assert "torch 2.13.0" in report and "workers: 1" in report
    links = [ln.split("](")[1].rstrip(")") for ln in report.splitlines() if ln.startswith("![")]
    assert len(links) >= 4 and all((out / link).exists() for link in links)


def test_cli_formats_and_modes(fetch, tmp_path):
    out = tmp_path / "r"
    assert main([str(fetch), "--out", str(out), "--tables-only", "--format", "csv", "--quiet"]) == 0
    assert (out / "fetchreach" / "main.csv").exists() and not (out / "fetchreach" / "main.md").exists()
    assert not (out / "fetchreach" / "curves.png").exists()
    assert main([str(fetch), "--out", str(out), "--figures-only"]) == 0
    assert (out / "fetchreach" / "curves.pdf").exists() and not (out / "report.md").exists()
    # make ablation: --out reports/<sweep> writes into that folder itself
    assert main([str(fetch), "--out", str(tmp_path / "reports" / "fetchreach"), "--tables-only", "--quiet"]) == 0
    assert (tmp_path / "reports" / "fetchreach" / "main.tex").exists()
    assert main([str(fetch), "--metric", "train/success_rate", "--out", str(out), "--tables-only", "--quiet"]) == 0


def test_cli_bad_metric_and_format(fetch, tmp_path, capsys):
    assert main([str(fetch), "--metric", "test/nope", "--out", str(tmp_path)]) == 2
    assert main([str(fetch), "--format", "md,xls", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0].startswith("error: --metric: 'test/nope' is not in the results; have: ")
    assert err[1].startswith("error: --format:")


@pytest.mark.parametrize("where, says", [
    ("a_file", r"--out \S+a_file: not a folder; allowed: a folder this user can create or write$"),
    ("a_file/sub", r"--out \S+a_file/sub: \S+a_file is not a folder; allowed: a folder"),
    ("/proc/cher_sweep_out", r"--out /proc/cher_sweep_out: writing failed \(.*\); what was written before stays$")])
def test_an_out_folder_that_cannot_be_written_is_one_line(fetch, tmp_path, capsys, where, says):
    """A --out that is a file (or under one) is refused before the sweeps are read (exit 2); one whose
    writing fails later (mkdir in /proc fails, even for root) ends in one line too (exit 1), no traceback."""
    if where.startswith("/proc") and not Path("/proc/self").is_dir():
        pytest.skip("needs Linux's /proc")
    (tmp_path / "a_file").write_text("mine")
    out = where if where.startswith("/") else str(tmp_path / where)
    rc = main([str(fetch), "--out", out, "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == (1 if where.startswith("/proc") else 2) and len(err) == 1, err
    assert re.search(says, err[0]) and err[0].startswith("error: "), err
    assert (tmp_path / "a_file").read_text() == "mine"


def test_figures_have_one_axes_per_env(tmp_path):
    sw = make_sweep(tmp_path, "hands", paper_like(ENVS, seeds=range(3)), epochs=4)
    curves = config_curves(load_sweeps(sw).frame)
    fig = fig_curves(curves)
    assert len(fig.axes) == 3 and [a.get_title() for a in fig.axes] == list(ENVS)
    assert len(fig.axes[0].get_lines()) == 4  # one median line per method
    plt.close(fig)
    fig = fig_ablation(curves)
    assert len(fig.axes) == 3
    plt.close(fig)


def test_ablation_figure_one_line_per_value(lam):
    curves = config_curves(load_sweeps(lam).frame)
    fig = fig_ablation(curves)
    assert len(fig.axes) == 2
    labels = [ln.get_label() for ln in fig.axes[0].get_lines()]
    assert labels == ["λ0=0", "λ0=0.5", "CHER", "λ0=2", "HER"]  # λ0 = 1: the default CHER, named as everywhere
    plt.close(fig)


def test_selection_scatter_early_and_late(fetch):
    row = load_sweeps(fetch).frame.query("method == 'cher'").iloc[0]
    files = snapshot_files(row["trial_dir"], row["seed"])
    snaps = [load_snapshot(files[1]), load_snapshot(files[10])]
    fig = fig_selection(snaps)
    assert len(fig.axes) == 2 and fig.axes[1].get_title().startswith("epoch 10")
    colours = [tuple(np.round(c.get_facecolor()[0][:3], 2)) for c in fig.axes[0].collections]
    assert len(colours) == 3  # candidates, selected, desired
    plt.close(fig)


def test_project_2d():
    a = np.arange(12, dtype=float).reshape(4, 3)
    (p,), labels = project_2d([a])
    np.testing.assert_array_equal(p, a[:, :2]) and None
    assert labels == ("x", "y")
    rng = np.random.default_rng(0)
    hi = rng.normal(size=(50, 15)) * np.r_[10.0, 5.0, np.full(13, 0.1)]
    (q, r), labels = project_2d([hi[:30], hi[30:]])
    assert q.shape == (30, 2) and r.shape == (20, 2) and labels[0].startswith("PC1")
    assert np.var(np.r_[q, r][:, 0]) > np.var(np.r_[q, r][:, 1])


def test_comparison_markdown_for_the_sweep_cli(fetch):
    from analysis import comparison_markdown
    text = comparison_markdown(fetch)
    assert text.startswith("fetchreach:") and "| FetchReach-v4 | CHER |" in text and "P(CHER > HER)" in text
