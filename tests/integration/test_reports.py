"""reports/ holds committed results: every table and the claims block regenerate exactly from the
committed data (reports/data), so no number there is typed by hand."""

from __future__ import annotations

from pathlib import Path

import pytest

from analysis import __main__ as analysis_cli
from analysis import calibration as calibration_cli
from analysis import claims as C
from analysis import plan_tables
from analysis.load import load_sweeps

ROOT = Path(__file__).resolve().parents[2]
REPORTS = ROOT / "reports"
# A plan's folder (analysis.decide: looks.json and look<k>/ of sweeps) is not a sweep; tests/analysis/test_decide.py
# checks its decision.md.
SWEEPS = sorted(p for p in (REPORTS / "data").iterdir() if p.is_dir() and not (p / "looks.json").exists()) \
    if (REPORTS / "data").is_dir() else []
GENERATED = (".md", ".csv", ".tex")


def test_there_is_committed_data():
    assert SWEEPS, "reports/data holds the exported sweeps behind reports/"


@pytest.mark.parametrize("data", SWEEPS, ids=[p.name for p in SWEEPS])
def test_committed_tables_regenerate_exactly(data, tmp_path):
    # The same command as reports/sweeps.sh, tables only (PNG bytes depend on the font stack).
    assert analysis_cli.main([str(data), "--out", str(tmp_path), "--tables-only", "--quiet"]) == 0
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.suffix in GENERATED)
    committed = sorted(p.relative_to(REPORTS) for p in (REPORTS / data.name).rglob("*")
                       if p.suffix in GENERATED and p.name != BUDGETS)
    assert made and made == committed
    for rel in made:
        assert (tmp_path / rel).read_text() == (REPORTS / rel).read_text(), f"reports/{rel} differs from its data"
    assert list((REPORTS / data.name).glob("curves.png")), "each sweep's curves are committed as PNG"


POOLS = sorted((REPORTS / "pools").glob("*.txt"))


def pool_folders(listing: Path) -> list[str]:
    """The folders a pool's list names (reports/sweeps.sh expands the same lines with the shell's sorted globs)."""
    lines = [ln.strip() for ln in listing.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return [str(p) for ln in lines for p in sorted(ROOT.glob(ln))]


@pytest.mark.parametrize("listing", POOLS, ids=[p.stem for p in POOLS])
def test_committed_pools_regenerate_exactly(listing, tmp_path):
    """A pooled sweep's tables (``python -m analysis FOLDERS --pool NAME``, reports/sweeps.sh's fig3_methods)
    regenerate from the folders its list names."""
    folders = pool_folders(listing)
    assert folders, f"{listing.name} names no folder"
    assert analysis_cli.main(folders + ["--pool", listing.stem, "--out", str(tmp_path), "--tables-only",
                                        "--quiet"]) == 0
    made = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*") if p.suffix in GENERATED)
    committed = sorted(p.relative_to(REPORTS) for p in (REPORTS / listing.stem).rglob("*") if p.suffix in GENERATED)
    assert made and made == committed
    for rel in made:
        assert (tmp_path / rel).read_text() == (REPORTS / rel).read_text(), f"reports/{rel} differs from its data"


BUDGETS = "budgets.md"  # analysis.calibration's table (reports/sweeps.sh), where a sweep has one


@pytest.mark.parametrize("data", [p for p in SWEEPS if (REPORTS / p.name / BUDGETS).exists()],
                         ids=lambda p: p.name)
def test_committed_budget_tables_regenerate_exactly(data, capsys):
    assert calibration_cli.main([str(data)]) == 0
    assert capsys.readouterr().out == (REPORTS / data.name / BUDGETS).read_text()


@pytest.fixture(scope="module")
def committed():
    results = load_sweeps([REPORTS / "data"])
    return results, C.decide_results(results)


def test_claims_block_regenerates_exactly(committed):
    results, decided = committed
    readme = (REPORTS / "README.md").read_text()
    states = C.plan_states(REPORTS / "plans", [REPORTS / "data"])
    blocks, rows = C.readme_blocks(C.with_plans(decided, states), results, states, REPORTS / "data", REPORTS)
    text = readme
    for markers, b in blocks:
        text = C.splice(text, b, markers)
    assert text == readme, "reports/README.md: rerun python -m analysis.claims reports/data --readme reports/README.md"
    block = blocks[1][1]
    assert len(rows) >= len(C.CLAIMS) and (REPORTS / C.FOREST_DIR / "overview.png").stat().st_size > 0
    assert "(claims/overview.png)" in readme
    for d in C.with_plans(decided, states):  # each claim's forest plot, linked from the block, is committed beside it
        if d.from_plans or any(o.expect != "spread" for o in d.outcomes):
            assert f"({C.FOREST_DIR}/{C.slug(d.claim)}.png)" in block
            assert (REPORTS / C.FOREST_DIR / f"{C.slug(d.claim)}.png").stat().st_size > 0


def test_plans_tables_regenerate_exactly():
    """The plans' per-check table and the plans table in reports/README.md are analysis.claims' output from
    reports/plans and each plan's committed looks.json (which it checks are the runner's)."""
    readme = (REPORTS / "README.md").read_text()
    blocks = C.plan_blocks(C.plan_states(REPORTS / "plans", [REPORTS / "data"]), REPORTS)
    assert [m for m, _ in blocks] == [plan_tables.LOOKS_MARKERS, plan_tables.PLANS_MARKERS]
    text = readme
    for markers, block in blocks:
        text = C.splice(text, block, markers)
    assert text == readme, "reports/README.md: rerun python -m analysis.claims reports/data --readme reports/README.md"
    for plan in sorted((REPORTS / "plans").glob("*.yaml")):
        assert f"[`{plan.stem}`](plans/{plan.name})" in readme


def test_every_claim_check_is_its_sweeps_decision(committed):
    """One decision per pair: a check's Holm p and separation are its row's in the committed
    reports/<sweep>/pairwise.csv (the pair either way round, P(X > Y) turned over with it)."""
    import pandas as pd

    _, decided = committed
    n = 0
    for d in decided:
        pw = pd.read_csv(REPORTS / d.claim.sweep / "pairwise.csv") if d.outcomes else None
        for o in d.outcomes:
            if o.expect == "spread":
                continue
            measure = "auc" if o.measure == "AUC" else "final"
            fam = pw[(pw["env"] == d.claim.env) & (pw["measure"] == measure)]
            same = fam[(fam["x"] == o.x) & (fam["y"] == o.y)]
            turned = fam[(fam["x"] == o.y) & (fam["y"] == o.x)]
            assert len(same) + len(turned) == 1, (d.claim.figure, o.x, o.y)
            r = (same if len(same) else turned).iloc[0]
            assert r["p_holm"] == pytest.approx(o.p_holm, abs=1e-12), (d.claim.figure, o.x, o.y)
            assert bool(r["separated"]) == o.separated, (d.claim.figure, o.x, o.y)
            want = r["p_improve"] if len(same) else 1 - r["p_improve"]
            assert o.p_improve == pytest.approx(want, abs=1e-12)
            n += 1
    assert n >= 30


@pytest.mark.slow
def test_committed_outcomes_do_not_depend_on_the_bootstrap_seed(committed):
    """Three bootstrap seeds give the same committed outcomes (a borderline one stays labelled so)."""
    results, decided = committed
    want = [[(o.x, o.y, o.measure, o.result) for o in d.outcomes] + [d.verdict] for d in decided]
    for seed in (1, 2):
        got = [[(o.x, o.y, o.measure, o.result) for o in d.outcomes] + [d.verdict]
               for d in C.decide_results(results, seed=seed)]
        assert got == want, seed


def test_the_same_run_in_two_sweeps_has_the_same_curve():
    """Reproducible across processes and sweeps: a (config, seed) trained in two committed sweeps
    (HER, the reference of every ablation; CHER at its defaults, with and without selection
    snapshots) has identical curves in everything but wall-clock time and the sweep's own names."""
    import csv
    import json
    from collections import defaultdict

    runs = defaultdict(list)
    for prov in sorted((REPORTS / "data").glob("*/*/provenance.json")):
        for cfg in json.loads(prov.read_text())["train_configs"].values():
            cfg = {k: v for k, v in cfg.items() if k != "snapshot_epochs"}  # snapshots only read the state
            runs[json.dumps(cfg, sort_keys=True)].append(prov.parent / "curves.csv")
    skip = {"sweep", "trial_id", "group_id"}
    repeated = [paths for paths in runs.values() if len(paths) > 1]
    assert repeated, "no run is in two committed sweeps"
    for paths in repeated:
        curves = [[{k: v for k, v in r.items() if k not in skip and "time" not in k and "per_s" not in k}
                   for r in csv.DictReader(p.open())] for p in paths]
        assert all(c == curves[0] for c in curves[1:]), [str(p.relative_to(REPORTS)) for p in paths]
