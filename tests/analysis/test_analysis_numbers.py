"""Every number the analysis writes, on skewed hand-computed data.

Five seeds whose finals are skewed, e.g. [0, .1, .2, .9, 1]: median .2, mean .44, IQM .4 all
differ, so a table that reports the wrong statistic fails. Epoch 2 differs from the final epoch 3
(and holds the best median for some configurations), so "final" cannot silently mean the best or
the previous epoch. Values are looked up by column name and row label, never by position, so
tables may gain columns.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from scipy import stats as sps

from analysis.__main__ import main
from analysis.synthetic import TrialSpec, make_sweep

E1, E2 = "FetchReach-v4", "HandReach-v3"
# finals (epoch 3) per env and configuration; seed s gets FINALS[...][PERM[s]]
FINALS = {
    (E1, "her", None): [0.0, 0.1, 0.2, 0.9, 1.0],
    (E1, "cher", 1.0): [0.15, 0.3, 0.5, 0.95, 1.0],
    (E1, "cher", 0.0): [0.0, 0.02, 0.05, 0.1, 0.8],
    (E2, "her", None): [0.2, 0.3, 0.6, 0.8, 1.0],
    (E2, "cher", 1.0): [0.1, 0.3, 0.4, 0.7, 0.9],
    (E2, "cher", 0.0): [0.0, 0.0, 0.0, 0.0, 0.0],
}
# epoch 2: every seed the same value; epoch 1: 0
EPOCH2 = {(E1, "her", None): 0.3, (E1, "cher", 1.0): 0.6, (E1, "cher", 0.0): 0.1,
          (E2, "her", None): 0.5, (E2, "cher", 1.0): 0.2, (E2, "cher", 0.0): 0.0}
PERM = [3, 0, 4, 1, 2]  # seeds do not come in sorted order
LABEL = {"her": "HER", 1.0: "CHER", 0.0: "CHER λ0=0"}  # λ0 = 1 is the default CHER


def curve(cfg, seed, epoch):
    key = (cfg["env"], cfg["method"], cfg["lambda0"])
    if epoch == 1:
        return 0.0
    if epoch == 2:
        return EPOCH2[key]
    return FINALS[key][PERM[seed]]


def trials(envs=(E1, E2), lambdas=(0.0, 1.0), her_done=None):
    out = [TrialSpec(env=e, method="cher", seeds=(s,), cher={"lambda0": v}) for e in envs for v in lambdas
           for s in range(5)]
    out += [TrialSpec(env=e, method="her", seeds=(s,), epochs_done=her_done if s == 0 else None)
            for e in envs for s in range(5)]
    return out


def label(key):
    return LABEL["her"] if key[1] == "her" else LABEL[key[2]]


# Function-scoped on purpose: mutmut credits the functions a fixture calls to the first test that
# uses it, so a module-scoped fixture would hide most of these tests from `make mutation`.
@pytest.fixture
def written(tmp_path):
    root = tmp_path
    sweep = make_sweep(root / "results", "skewed", trials(), epochs=3, curve=curve)
    out = root / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "300"]) == 0
    return out / "skewed"


# ---- markdown tables, by header ---------------------------------------------------------

def md_tables(text):
    """Every Markdown table in text → list of rows as {header: cell}."""
    tables, block = [], []
    for line in text.splitlines() + [""]:
        if line.startswith("|"):
            block.append([c.strip() for c in line.strip().strip("|").split(" | ")])
        elif block:
            head, rows = block[0], [r for r in block[2:]]
            tables.append([dict(zip(head, r)) for r in rows])
            block = []
    return tables


def nums(cell):
    return [float(x) for x in re.findall(r"-?\d+\.\d+|-?\d+", cell.replace("**", ""))]


def find(rows, **kw):
    hits = [r for r in rows if all(r.get(k) == v for k, v in kw.items())]
    assert len(hits) == 1, (kw, rows)
    return hits[0]


# ---- expected values, by hand -------------------------------------------------------------

MAIN = {  # final_median, q25, q75, best_median, best_epoch, auc, epochs_to_0.5
    (E1, "her", None): (0.2, 0.1, 0.9, 0.3, 2, (0 + 0.3 + 0.2) / 3, None),
    (E1, "cher", 1.0): (0.5, 0.3, 0.95, 0.6, 2, (0 + 0.6 + 0.5) / 3, 2),
    (E1, "cher", 0.0): (0.05, 0.02, 0.1, 0.1, 2, (0 + 0.1 + 0.05) / 3, None),
    (E2, "her", None): (0.6, 0.3, 0.8, 0.6, 3, (0 + 0.5 + 0.6) / 3, 2),
    (E2, "cher", 1.0): (0.4, 0.3, 0.7, 0.4, 3, (0 + 0.2 + 0.4) / 3, None),
    (E2, "cher", 0.0): (0.0, 0.0, 0.0, 0.0, 1, 0.0, None),
}
IQM = {  # middle 3 of 5 per env; middle 6 of 10 over both envs
    (E1, "her", None): (0.1 + 0.2 + 0.9) / 3, (E1, "cher", 1.0): (0.3 + 0.5 + 0.95) / 3,
    (E1, "cher", 0.0): (0.02 + 0.05 + 0.1) / 3, (E2, "her", None): (0.3 + 0.6 + 0.8) / 3,
    (E2, "cher", 1.0): (0.3 + 0.4 + 0.7) / 3,
    (E2, "cher", 0.0): 0.0,
    ("all", "her", None): (0.2 + 0.2 + 0.3 + 0.6 + 0.8 + 0.9) / 6,
    ("all", "cher", 1.0): (0.3 + 0.3 + 0.4 + 0.5 + 0.7 + 0.9) / 6,
    ("all", "cher", 0.0): (0.02 + 0.05) / 6,
}
# P(X > Y) + ½ P(X = Y) over the 25 seed pairs, X = CHER, Y = HER
P_IMPROVE = {(E1, 1.0): (16 + 0.5) / 25, (E1, 0.0): (6 + 1) / 25, (E2, 1.0): (10 + 0.5) / 25, (E2, 0.0): 0.0}
P_IMPROVE[("all", 1.0)] = (P_IMPROVE[(E1, 1.0)] + P_IMPROVE[(E2, 1.0)]) / 2
P_IMPROVE[("all", 0.0)] = (P_IMPROVE[(E1, 0.0)] + P_IMPROVE[(E2, 0.0)]) / 2


def test_the_data_is_skewed_enough_to_tell_statistics_apart():
    for v in FINALS.values():
        if np.ptp(v):
            assert len({round(np.median(v), 6), round(np.mean(v), 6), round(sps.trim_mean(v, 0.25), 6)}) == 3


def test_main_table_numbers(written):
    csv = pd.read_csv(written / "main.csv")
    md = md_tables((written / "main.md").read_text())[0]
    for key, (med, q25, q75, best, best_ep, auc, to05) in MAIN.items():
        env = key[0]
        r = csv[(csv["env"] == env) & (csv["label"] == label(key))]
        assert len(r) == 1, key
        r = r.iloc[0]
        assert r["final_epoch"] == 3 and r["n_seeds"] == 5
        assert (r["final_median"], r["final_q25"], r["final_q75"]) == pytest.approx((med, q25, q75)), key
        assert r["best_median"] == pytest.approx(best) and r["best_epoch"] == best_ep, key
        assert r["auc_of_median"] == pytest.approx(auc), key
        assert (None if pd.isna(r["epochs_to_0.5"]) else int(r["epochs_to_0.5"])) == to05, key
        assert pd.isna(r["epochs_to_0.9"]), key
        m = find(md, env=env, method=label(key))
        assert nums(m["final median (IQR)"]) == pytest.approx([med, q25, q75], abs=0.005)
        assert nums(m["best median (epoch)"]) == pytest.approx([best, best_ep], abs=0.005)
        assert nums(m["AUC of median"]) == pytest.approx([auc], abs=0.005)
        assert m["n seeds"] == "5"
    # the best configuration per env, by final median, is marked
    best = csv[csv["best"]]
    assert sorted(zip(best["env"], best["label"])) == [(E1, "CHER"), (E2, "HER")]
    assert find(md, env=E1, method="CHER")["final median (IQR)"].startswith("**0.50**")
    assert "**" not in find(md, env=E1, method="HER")["final median (IQR)"]
    tex = (written / "main.tex").read_text()
    her_line = next(ln for ln in tex.splitlines() if ln.startswith("FetchReach-v4 & HER"))
    assert "0.20 (0.10--0.90)" in her_line


def test_ablation_table_numbers(written):
    csv = pd.read_csv(written / "ablation.csv")
    assert set(csv["method"]) == {"cher", "her"}
    md = md_tables((written / "ablation.md").read_text())[0]
    for key, (med, q25, q75, *_rest) in MAIN.items():
        env, method, lam = key
        if method == "cher":
            r = csv[(csv["env"] == env) & (csv["lambda0"] == lam)]
            m = find(md, env=env, method="CHER", **{"λ0": f"{lam:g}"})
        else:
            r = csv[(csv["env"] == env) & (csv["method"] == "her")]
            m = find(md, env=env, method="HER")
        assert len(r) == 1, key
        assert (r.iloc[0]["final_median"], r.iloc[0]["final_q25"], r.iloc[0]["final_q75"]) == pytest.approx(
            (med, q25, q75)), key
        assert nums(m["final median (IQR)"]) == pytest.approx([med, q25, q75], abs=0.005)


def test_iqm_table_numbers(written):
    csv = pd.read_csv(written / "iqm.csv")
    tables = md_tables((written / "stats.md").read_text())
    md = next(t for t in tables if t and any(h.startswith("IQM") for h in t[0]))
    iqm_head = next(h for h in md[0] if h.startswith("IQM"))
    assert len(csv) == len(IQM)
    for key, want in IQM.items():
        env = key[0] if key[0] != "all" else "all (2 envs)"
        r = csv[(csv["env"] == env) & (csv["label"] == label(key))]
        assert len(r) == 1, key
        r = r.iloc[0]
        assert r["iqm"] == pytest.approx(want), key
        assert r["n_runs"] == (10 if key[0] == "all" else 5)
        assert r["lo"] - 1e-12 <= r["iqm"] <= r["hi"] + 1e-12
        assert nums(find(md, env=env, configuration=label(key))[iqm_head])[0] == pytest.approx(want, abs=0.005)
    # a constant set of finals has a degenerate interval at its value
    zero = csv[(csv["env"] == E2) & (csv["label"] == "CHER λ0=0")].iloc[0]
    assert (zero["lo"], zero["hi"]) == (0.0, 0.0)


def test_comparisons_numbers_and_direction(written):
    """P(CHER > HER) per env is pairwise.csv's (with its Holm p: one decision per pair); comparisons.csv
    keeps only the aggregate over envs."""
    from analysis.stats import mann_whitney_exact_p

    pw = pd.read_csv(written / "pairwise.csv")
    pw = pw[pw["measure"] == "final"]
    csv = pd.read_csv(written / "comparisons.csv")
    tables = md_tables((written / "stats.md").read_text())
    md = next(t for t in tables if t and any(h.startswith("P(X > Y)") for h in t[0]) and "Holm p" in t[0])
    p_head = next(h for h in md[0] if h.startswith("P(X > Y)"))
    assert set(csv["env"]) == {"all (2 envs)"} and len(csv) == 2
    for (env, lam), want in P_IMPROVE.items():
        if env == "all":
            r = csv[csv["x"] == LABEL[lam]]
            assert len(r) == 1 and pd.isna(r["epoch"].iloc[0]) and pd.isna(r["mann_whitney_p"].iloc[0])
            r = r.iloc[0]
        else:
            r = pw[(pw["env"] == env) & (pw["x"] == LABEL[lam]) & (pw["y"] == "HER")]
            assert len(r) == 1, (env, lam)
            r = r.iloc[0]
            assert r["epoch"] == 3  # the final epoch, which every seed of both reached
            x = [FINALS[(env, "cher", lam)][PERM[s]] for s in range(5)]
            y = [FINALS[(env, "her", None)][PERM[s]] for s in range(5)]
            assert r["mann_whitney_p"] == pytest.approx(mann_whitney_exact_p(np.array(x), np.array(y))[0])
            m = find(md, env=env, measure="final", X=LABEL[lam], Y="HER")
            assert nums(m[p_head])[0] == pytest.approx(want, abs=0.005)
        assert r["y"] == "HER" and r["sweep"] == "skewed"
        assert r["p_improve"] == pytest.approx(want), (env, lam)  # P(CHER > HER), not P(HER > CHER)
        assert r["lo"] - 1e-12 <= r["p_improve"] <= r["hi"] + 1e-12
    # direction in words: HER is the better one where P(CHER > HER) = 0
    st = pw[(pw["env"] == E2) & (pw["x"] == "CHER λ0=0") & (pw["y"] == "HER")].iloc[0]
    assert bool(st["separated"]) and st["hi"] < 0.5
    assert st["statement"].startswith(f"{E2}, final: HER beats CHER λ0=0 (5 vs 5 seeds)")
    assert "P(CHER λ0=0 > HER) = 0.00" in st["statement"]
    agg = csv[csv["x"] == "CHER"].iloc[0]
    assert agg["statement"].startswith("all 2 envs: ") and "10 vs 10 runs over 2 envs" in agg["statement"]
    close = pw[(pw["env"] == E1) & (pw["x"] == "CHER") & (pw["y"] == "HER")].iloc[0]
    assert not bool(close["separated"]) and "cannot separate CHER from HER" in close["statement"]
    assert "seeds per arm" in close["statement"]  # what it would take
    listed = (written / "stats.md").read_text()
    assert f"- {st['statement']}" in listed and f"- {close['statement']}" in listed


def test_final_means_the_last_epoch_every_seed_reached(tmp_path):
    """One HER seed stopped after epoch 2: HER's final is epoch 2, the comparison with CHER is at
    epoch 2 for both, and the table says so."""
    sweep = make_sweep(tmp_path / "results", "running", trials(envs=(E1,), lambdas=(1.0,), her_done=2), epochs=3,
                       curve=curve)
    out = tmp_path / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "200"]) == 0
    csv = pd.read_csv(out / "running" / "main.csv")
    her = csv[csv["method"] == "her"].iloc[0]
    cher = csv[csv["method"] == "cher"].iloc[0]
    assert her["final_epoch"] == 2 and her["final_median"] == pytest.approx(0.3)
    assert her["best_median"] == pytest.approx(0.3) and her["auc_of_median"] == pytest.approx(0.15)
    assert "1/5 unfinished (epoch 2/3)" in her["note"]
    assert cher["final_epoch"] == 3 and cher["final_median"] == pytest.approx(0.5)
    assert len(pd.read_csv(out / "running" / "comparisons.csv")) == 0  # one env: no aggregate row
    comp = pd.read_csv(out / "running" / "pairwise.csv").query("measure == 'final'").iloc[0]
    assert comp["epoch"] == 2 and comp["p_improve"] == pytest.approx(1.0)  # .6 vs .3 on every pair
    assert comp["statement"].startswith(f"{E1}, final: CHER beats HER")
    assert math.isclose(pd.read_csv(out / "running" / "iqm.csv").query("label == 'HER'")["iqm"].iloc[0], 0.3)


def test_main_csv_writes_integer_epochs_and_the_planned_epochs(written):
    raw = pd.read_csv(written / "main.csv", dtype=str, keep_default_na=False)
    for col in ("best_epoch", "epochs_to_0.5", "final_epoch", "epochs_planned", "n_seeds", "n_unfinished"):
        assert all(re.fullmatch(r"\d*", v) for v in raw[col]), (col, list(raw[col]))  # 2, not 2.0
    assert set(raw["epochs_planned"]) == {"3"} and set(raw["n_unfinished"]) == {"0"}


def test_best_is_marked_to_the_shown_precision_and_epoch_labels_survive_gaps(tmp_path):
    """Two configurations whose final medians print the same (0.50) are both best; an epoch every
    run skipped keeps the epoch numbers (epochs to 0.5 is the epoch label, not the column index)."""
    def c(cfg, seed, epoch):
        return 0.0 if epoch == 1 else (0.501 if cfg["lambda0"] == 0.0 else 0.504)

    trials = [TrialSpec(method="cher", seeds=(s,), cher={"lambda0": v}) for v in (0.0, 1.0) for s in range(5)]
    sweep = make_sweep(tmp_path / "results", "ties", trials + [TrialSpec(method="her", seeds=(s,)) for s in range(5)],
                       epochs=3, curve=lambda cfg, s, e: 0.0 if cfg["method"] == "her" else c(cfg, s, e))
    for f in sweep.glob("*/curves.csv"):  # no run reported epoch 2 (an empty rate in a row is refused)
        head, *rows = f.read_text().splitlines(keepends=True)
        ep = head.split(",").index("epoch")
        f.write_text(head + "".join(r for r in rows if r.split(",")[ep] != "2"))
    out = tmp_path / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "50"]) == 0
    csv = pd.read_csv(out / "ties" / "main.csv")
    cher = csv[csv["method"] == "cher"]
    assert cher["best"].all() and not csv[csv["method"] == "her"]["best"].any()
    assert (cher["final_epoch"] == 3).all() and (cher["epochs_to_0.5"] == 3).all()
    abl = md_tables((out / "ties" / "ablation.md").read_text())[0]
    assert find(abl, method="HER")["λ0"] == "—"


def test_ablation_over_a_string_factor_leaves_her_blank(tmp_path):
    trials = [TrialSpec(method="cher", seeds=(s,), cher={"variant": v}) for v in ("authors", "paper") for s in range(5)]
    trials += [TrialSpec(method="her", seeds=(s,)) for s in range(5)]
    sweep = make_sweep(tmp_path / "results", "variants", trials, epochs=2)
    out = tmp_path / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "50"]) == 0
    abl = md_tables((out / "variants" / "ablation.md").read_text())[0]
    assert find(abl, method="HER")["variant"] == "—"
    assert sorted(r["variant"] for r in abl if r["method"] == "CHER") == ["authors", "paper"]


def test_bootstrap_replicates_follow_the_cli(tmp_path):
    """--bootstrap 1: one replicate, so every interval collapses to a point (the aggregates' too)."""
    sweep = make_sweep(tmp_path / "results", "one", trials(), epochs=3, curve=curve)
    out = tmp_path / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "1"]) == 0
    for name in ("comparisons.csv", "iqm.csv"):
        t = pd.read_csv(out / "one" / name)
        assert len(t) and (t["lo"] == t["hi"]).all(), name


def test_no_baseline_gives_an_empty_comparisons_table_with_its_columns(tmp_path):
    from analysis import load_sweeps
    from analysis.curves import config_curves
    from analysis.tables import comparisons

    sweep = make_sweep(tmp_path / "results", "cheronly", [TrialSpec(method="cher", seeds=(s,)) for s in range(3)],
                       epochs=2)
    df, comps = comparisons(config_curves(load_sweeps(sweep).frame), np.random.default_rng(0), reps=10)
    assert len(df) == 0 and comps == []
    assert {"sweep", "env", "epoch", "x", "y", "n_x", "n_y", "p_improve", "lo", "hi", "mann_whitney_p",
            "separated", "statement"} <= set(df.columns)


def test_a_one_epoch_sweep_has_its_numbers(tmp_path):
    sweep = make_sweep(tmp_path / "results", "short", [TrialSpec(method="her", seeds=(s,)) for s in range(5)],
                       epochs=1, curve=lambda cfg, s, e: FINALS[(E1, "her", None)][PERM[s]])
    out = tmp_path / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "50"]) == 0
    r = pd.read_csv(out / "short" / "main.csv").iloc[0]
    assert r["final_epoch"] == 1 and r["final_median"] == pytest.approx(0.2) and r["auc_of_median"] == pytest.approx(0.2)


def test_an_env_without_the_baseline_does_not_end_the_comparisons(tmp_path):
    trials = [TrialSpec(env=E1, method="cher", seeds=(s,)) for s in range(3)]  # FetchReach: no HER
    trials += [TrialSpec(env=E2, method=m, seeds=(s,)) for m in ("her", "cher") for s in range(3)]
    sweep = make_sweep(tmp_path / "results", "partial", trials, epochs=2)
    out = tmp_path / "reports"
    assert main([str(sweep), "--out", str(out), "--tables-only", "--quiet", "--bootstrap", "50"]) == 0
    assert set(pd.read_csv(out / "partial" / "pairwise.csv")["env"]) == {E2}
