"""One name per configuration, read from the committed sweeps in reports/data."""

import dataclasses
import math
from pathlib import Path

import pytest

from analysis import load_sweeps
from analysis import curves as T
from cher_sweep import config as C

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "reports" / "data"
# The five FetchReach sweeps in which the default CHER runs (Fig. 2a, Fig. 4, Fig. 5, the η sweep, B5).
SWEEPS = ("fetchreach", "fetchreach_lambda0", "fetchreach_fixed_lambda", "fetchreach_eta", "fetchreach_cher_variants")


@pytest.fixture(scope="module")
def curves():
    res = load_sweeps([DATA / s for s in SWEEPS])
    return T.config_curves(res.frame, config_columns=res.config_columns)


def is_default_cher(c):
    defaults = T._cher_defaults()
    return c.method == "cher" and all(T._is_default(v, defaults[k]) for k, v in c.key.items() if k in defaults)


def test_the_defaults_are_cher_configs():
    want = {f.name: f.default for f in dataclasses.fields(C.CherConfig) if f.name != "eta"}
    assert dict(T.CHER_DEFAULTS) == want
    assert math.isclose(T.CHER_DEFAULTS["lambda_growth_per_epoch"], C.AUTHORS_LAMBDA_GROWTH_PER_EPOCH, rel_tol=1e-12)


def test_the_base_cher_has_one_name_in_all_five_sweeps(curves):
    base = {}
    for c in curves:
        if is_default_cher(c):
            assert c.sweep not in base, f"{c.sweep}: two default CHER configurations"
            base[c.sweep] = c.label
    assert sorted(base) == sorted(SWEEPS)
    # Where fixed-λ values are ablated, it is their curriculum reference, and says so.
    assert base.pop("fetchreach_fixed_lambda") == "CHER (curriculum)"
    assert set(base.values()) == {"CHER"}


def test_the_fixed_values_and_the_departures_are_named_by_what_departs(curves):
    labels = {c.sweep: [] for c in curves}
    for c in curves:
        labels[c.sweep].append(c.label)
    assert labels["fetchreach_fixed_lambda"] == ["HER"] + [f"CHER fixed λ={v}" for v in ("0", "0.1", "1", "10", "∞")] + [
        "CHER (curriculum)"]
    assert labels["fetchreach_lambda0"] == ["HER", "CHER λ0=0", "CHER λ0=0.01", "CHER λ0=0.1", "CHER", "CHER λ0=10"]
    assert "CHER variant=paper" in labels["fetchreach_cher_variants"]
    for sweep, ls in labels.items():
        assert len(ls) == len(set(ls)), f"{sweep}: two configurations share a name: {ls}"
        for lab in ls:  # the default's own values never name a configuration
            for default in ("variant=authors", "λ0=1,", "schedule=per_call_epoch_reset", "growth/epoch=1.2274"):
                assert default not in lab + ",", (sweep, lab)


def test_the_two_aucs_have_two_names():
    """The tables' AUC of the median curve and the decisions' per-run AUC are different numbers (HER on
    Fig. 2a: 0.083 and 0.115), so the committed tables call them differently."""
    for sweep in SWEEPS:
        head = (ROOT / "reports" / sweep / "main.md").read_text().splitlines()[2]
        assert "| AUC of median |" in head and "| AUC |" not in head, sweep
        assert "| mean AUC (95 % CI) |" in (ROOT / "reports" / sweep / "stats.md").read_text(), sweep
