"""Spec validation and --dry-run: no Ray is started here (fast, part of `make test`)."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from cher_sweep.sweep import run
from cher_sweep.schema import ConfigError
from cher_sweep.sweep.plan import plan
from cher_sweep.sweep.spec import SpecError, load_spec

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "search_spaces").glob("*.yaml"))

GOOD = """
name: t
scale: smoke
base: {env: FetchReach-v4}
grid:
  method: [her, cher]
"""


def write(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def cli_error(capsys, argv: list[str]) -> str:
    rc = run.main(argv)
    err = capsys.readouterr().err
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


# ---- every shipped spec is valid ------------------------------------------------------

@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_shipped_specs_validate(path):
    spec = load_spec(path)
    assert spec.description.strip(), "each spec says what it runs and how long it takes"
    assert spec.name == path.stem
    for scale in ("paper", "laptop", "smoke"):
        load_spec(path, scale=scale)


def test_expected_shipped_specs():
    names = {p.stem for p in SPECS}
    assert {"fetchreach", "baselines", "lambda0", "fixed_lambda", "eta", "cher_variants", "optuna", "smoke"} <= names


def test_fetchreach_and_baselines_shapes():
    fr = load_spec(ROOT / "search_spaces/fetchreach.yaml")
    assert sorted(p["method"] for p in fr.points) == ["cher", "ddpg", "her", "herebp"]
    assert fr.seeds == [0, 1, 2, 3, 4]
    bl = load_spec(ROOT / "search_spaces/baselines.yaml")
    assert len(bl.points) == 16 and len(bl.trials()) == 80
    lam = {p["env"]: bl.train_config(p, 0).cher.lambda0 for p in bl.points if p["method"] == "cher"}
    assert lam["HandManipulateBlockRotateXYZ-v1"] == 0.0  # Fig. 3
    assert all(v == 1.0 for e, v in lam.items() if "Block" not in e)


def test_fixed_lambda_includes_inf():
    fl = load_spec(ROOT / "search_spaces/fixed_lambda.yaml")
    vals = {fl.train_config(p, 0).cher.fixed_lambda for p in fl.points}
    assert math.inf in vals
    # every fixed-λ value runs the fixed schedule; the references (HER, curriculum CHER) do not
    assert all(fl.train_config(p, 0).cher.lambda_schedule == "fixed" for p in fl.points if "cher.fixed_lambda" in p)


def test_grid_union_and_overrides(tmp_path):
    p = write(tmp_path, """
        name: u
        scale: smoke
        base: {method: cher}
        grid:
          - {cher.lambda0: [0, 1]}
          - {cher.coverage_quirk: [false]}
          - {cher.lambda0: [1]}          # a repeat of a point above, dropped
        seeds: 3
    """)
    spec = load_spec(p, sets=["epochs=1", "cher.eta_form=per_call", "cher.eta=0.001"])
    assert spec.points == [{"cher.lambda0": 0}, {"cher.lambda0": 1}, {"cher.coverage_quirk": False}]
    assert spec.seeds == [0, 1, 2]
    cfg = spec.train_config(spec.points[2], 2)
    assert (cfg.epochs, cfg.cher.eta, cfg.cher.coverage_quirk, cfg.seed, cfg.scale) == (1, 0.001, False, 2, "smoke")
    assert len(spec.trials()) == 9
    assert load_spec(p, scale="laptop").train_config({}, 0).cycles == 2  # the laptop FetchReach preset


def test_search_block(tmp_path):
    p = write(tmp_path, """
        name: s
        scale: smoke
        base: {method: cher}
        seeds: [3, 4, 5]
        search:
          num_samples: 4
          seeds_per_trial: 2
          pruner: median
          space:
            cher.lambda0: {type: loguniform, low: 0.01, high: 10}
            cher.m: {type: int, low: 2, high: 4}
            cher.variant: {type: choice, values: [authors, paper]}
    """)
    spec = load_spec(p)
    assert spec.search.seeds_per_trial == 2 and spec.trial_seed_groups == [[3, 4]]
    assert len(spec.trials()) == 4


# ---- ten kinds of bad spec, through the CLI ---------------------------------------------

BAD = {
    "unknown key": ("gird: {method: [her]}\nname: t\n", "gird: got {'method': ['her']}; unknown key (did you mean 'grid'?)"),
    "wrong type": (GOOD + "  epochs: [ten]\n", "grid.epochs: got 'ten'; allowed: an integer"),
    "negative lambda0": (GOOD + "  cher.lambda0: [1, -0.5]\n", "grid.cher.lambda0: got -0.5; allowed: a value in [0.0, inf]"),
    "unknown env": (GOOD.replace("FetchReach-v4", "FetchRech-v4"),
                    "base.env: got 'FetchRech-v4'; allowed: a gymnasium-robotics goal env id"),
    "unknown method": (GOOD.replace("[her, cher]", "[her, chr]"),
                       "grid.method: got 'chr'; allowed: ddpg | her | cher | herebp (did you mean 'cher'?)"),
    "empty grid": (GOOD.replace("[her, cher]", "[]"), "grid.method: got []; allowed: a non-empty list of values"),
    "empty grid mapping": ("name: t\ngrid: {}\n", "grid: got {}; allowed: a mapping of dotted keys to non-empty lists"),
    "low > high": ("""
name: t
search:
  space:
    cher.lambda0: {type: uniform, low: 2, high: 1}
""", "search.space.cher.lambda0.low: got 2; allowed: low < high (high = 1)"),
    "invalid YAML": ("name: t\ngrid: {method: [her\n", "invalid YAML at line"),
    "seeds not integers": (GOOD + "seeds: [0, one]\n", "seeds: got [0, 'one']; allowed: a list of integers ≥ 0"),
    "search bound out of range": ("""
name: t
search:
  space:
    cher.lambda0: {type: uniform, low: -1, high: 1}
""", "search.space.cher.lambda0.low: got -1.0; allowed: a value in [0.0, inf]"),
    "negative base lambda0": ("name: t\nbase: {cher: {lambda0: -1}}\n", "base.cher.lambda0: got -1.0"),
    "grid with search": (GOOD + "search: {space: {cher.eta: {type: choice, values: [0]}}}\n",
                         "grid: got {'method': ['her', 'cher']}; not allowed with search"),
    "seed in base": ("name: t\nbase: {seed: 3}\n", "base.seed: got 3; not a base key; use the spec's `seeds`"),
    "checkpoint_every zero": ("name: t\ncheckpoint_every: 0\n", "checkpoint_every: got 0"),
}


@pytest.mark.parametrize("kind", list(BAD), ids=list(BAD))
def test_bad_spec_one_line_exit_2(tmp_path, capsys, kind):
    text, expected = BAD[kind]
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    line = cli_error(capsys, [str(p), "--dry-run"])
    assert line.startswith(f"error: {p}: "), line
    assert expected in line, line


def test_missing_file(capsys, tmp_path):
    line = cli_error(capsys, [str(tmp_path / "nope.yaml")])
    assert line == f"error: {tmp_path / 'nope.yaml'}: no such file"


def test_bad_set_override(capsys, tmp_path):
    p = write(tmp_path, GOOD)
    line = cli_error(capsys, [str(p), "--set", "cher.lambda0=-1"])
    assert line == "error: --set: cher.lambda0: got -1.0; allowed: a value in [0.0, inf]"
    line = cli_error(capsys, [str(p), "--set", "epochs"])
    assert line.startswith("error: --set: epochs")
    line = cli_error(capsys, [str(p), "--set", "seed=1"])
    assert "use the spec's `seeds`" in line


def test_load_spec_raises_typed_errors(tmp_path):
    with pytest.raises(SpecError):
        load_spec(tmp_path / "missing.yaml")
    with pytest.raises(ConfigError) as e:
        load_spec(write(tmp_path, GOOD.replace("[her, cher]", "[her, chr]")))
    assert e.value.key == "grid.method"


# ---- --dry-run -------------------------------------------------------------------------

def test_plan_budgets_without_measuring():
    spec = load_spec(ROOT / "search_spaces/fetchreach.yaml", scale="laptop")
    budgets, _ = plan(spec, measure=False)
    assert len(budgets) == 20
    b = budgets[0]
    # laptop FetchReach (the calibrated budget): 5 epochs × 2 cycles × 2 envs × T=50; 5 × 2 × 40 updates;
    # 5 × 50 test rollouts × 2 envs × T=50
    assert (b.env_steps, b.grad_steps, b.test_env_steps) == (1_000, 400, 25_000)


def test_dry_run_cli(capsys, tmp_path):
    p = write(tmp_path, GOOD)
    assert run.main([str(p), "--dry-run", "--set", "epochs=1"]) == 0
    out = capsys.readouterr().out
    assert "2 trials" in out and "core-hours" in out and "measured here" in out


# ---- inputs that would exhaust memory or the stack: one line each, fast ----------------------

def _laughs(levels: int, top: str = "bomb") -> str:
    """A "billion laughs" spec: 9 ** levels strings from a few hundred bytes of anchors and aliases."""
    lines = ['- &l0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    lines += [f"- &l{i} [" + ",".join([f"*l{i - 1}"] * 9) + "]" for i in range(1, levels)]
    return f"name: t\n{top}:\n" + "".join(f"  {line}\n" for line in lines)


def _fast_error(capsys, argv: list[str], limit_s: float = 0.5) -> str:
    import time
    t0 = time.perf_counter()
    line = cli_error(capsys, argv)
    assert time.perf_counter() - t0 < limit_s, line
    return line


def test_billion_laughs_refused_at_load(tmp_path, capsys):
    p = tmp_path / "bomb.yaml"
    p.write_text(_laughs(9))  # 9 ** 9 ≈ 387 million strings once expanded
    assert p.stat().st_size < 600
    line = _fast_error(capsys, [str(p), "--dry-run"])
    assert line == (f"error: {p}: 490,329,059 values with its YAML aliases expanded; "
                    "allowed: at most 1,000,000"), line
    line = _fast_error(capsys, [str(write(tmp_path, GOOD)), "--dry-run", "--set",
                                "x=[&a0 [1,1,1,1,1,1,1,1,1,1], " + ", ".join(
                                    f"&a{i} [" + ",".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 7)) + "]"])
    assert line.startswith("error: --set: x: got '[&a0 [1,1,") and "allowed: at most 1,000,000" in line, line


def test_error_message_shows_a_bounded_value(tmp_path, capsys):
    # 9 ** 6 ≈ 531,000 values: under the load limit, and its repr would run to megabytes.
    p = tmp_path / "big.yaml"
    p.write_text(_laughs(6, top="gird"))
    line = _fast_error(capsys, [str(p), "--dry-run"], limit_s=2.0)
    assert line.startswith(f"error: {p}: gird: got [['lol', ") and "unknown key (did you mean 'grid'?)" in line, line
    assert len(line) < 400


def test_short_repr_is_bounded():
    from cher_sweep.schema import ERROR_VALUE_CHARS, short_repr
    loop: list = [1]
    loop.append(loop)
    assert short_repr(loop).startswith("[1, [1, ") and len(short_repr(loop)) < 40
    assert short_repr({"a": 1}) == "{'a': 1}"  # small values read as repr() does
    assert len(short_repr("x" * 10**7)) == ERROR_VALUE_CHARS
    wide = [list(range(1000))] * 1000
    assert len(short_repr(wide)) <= ERROR_VALUE_CHARS and short_repr(wide).startswith("[[0, 1, 2")


@pytest.mark.parametrize("text, expected", [
    ("name: t\nbase: " + "[" * 20000 + "\n", "brackets nested more than 100 levels deep; allowed: at most 100 levels"),
    ("name: t\nbase:\n  " + "- " * 20000 + "x\n", "nested too deeply for the YAML parser; allowed: at most 100 levels"),
    ("name: t\nbase: &a [*a]\n", "a recursive YAML alias (a node inside itself); allowed: none"),
], ids=["flow", "block", "recursive"])
def test_deep_nesting_is_one_line(tmp_path, capsys, text, expected):
    p = tmp_path / "deep.yaml"
    p.write_text(text)
    assert _fast_error(capsys, [str(p), "--dry-run"], limit_s=2.0) == f"error: {p}: {expected}"


@pytest.mark.parametrize("seeds, expected", [
    ("300000000", ("error: command line: --seeds: got 300000000; allowed: a list of integers ≥ 0 and ≤ 2**32 - 1, "
                   "or a count ≥ 1 and ≤ 100,000")),
    (f"{2**70},{2**71}", f"error: command line: --seeds: got [{2**70}, {2**71}]; allowed: a list of integers ≥ 0"),
    ("4294967296", "error: command line: --seeds: got 4294967296; allowed:"),  # one number is a count
])
def test_seeds_are_bounded(tmp_path, capsys, seeds, expected):
    line = _fast_error(capsys, [str(write(tmp_path, GOOD)), "--seeds", seeds, "--dry-run"])
    assert line.startswith(expected), line


def test_seed_lists_stay_in_uint32(tmp_path):
    load_spec(write(tmp_path, GOOD + f"seeds: [0, {2**32 - 1}]\n"))
    with pytest.raises(ConfigError, match=r"^.*seeds: got \[0, 4294967296\]"):
        load_spec(write(tmp_path, GOOD + f"seeds: [0, {2**32}]\n"))
    from cher_sweep.config import TrainConfig
    with pytest.raises(ConfigError, match=r"seed: got 4294967296; allowed: an integer in \[0, 2\*\*32 - 1"):
        TrainConfig.from_dict({"seed": 2**32})


def test_trial_count_is_bounded(tmp_path, capsys):
    # 10 ** 6 grid points: refused before the product is built.
    wide = "name: t\nscale: smoke\ngrid:\n" + "".join(f"  k{i}: [{', '.join(map(str, range(10)))}]\n" for i in range(6))
    line = _fast_error(capsys, [str(write(tmp_path, wide)), "--dry-run"])
    assert line.endswith("grid: got '1,000,000 grid points'; allowed: at most 100,000 trials "
                         "(cher_sweep.sweep.spec.MAX_TRIALS)"), line
    # 100 points × 2,000 seeds: refused before any point is validated.
    line = _fast_error(capsys, [str(write(tmp_path, GOOD.replace("[her, cher]", str(list(range(1, 101)))).replace(
        "method:", "epochs:"))), "--seeds", "2000", "--dry-run"])
    assert line.endswith("grid: got '100 grid points × 2,000 seeds'; allowed: at most 100,000 trials "
                         "(cher_sweep.sweep.spec.MAX_TRIALS)"), line
    line = _fast_error(capsys, [str(write(tmp_path, "name: t\nsearch: {num_samples: 1000000, space: "
                                                    "{cher.lambda0: {type: uniform, low: 0, high: 1}}}\n")), "--dry-run"])
    assert "search.num_samples: got 1000000; allowed: at most 100,000 trials" in line, line


def test_sigint_watch_sees_a_signal_whoever_handles_it():
    import signal
    old = signal.signal(signal.SIGINT, lambda *_: None)  # as Tune's handler: it swallows the first Ctrl-C
    try:
        with run.SigintWatch() as quiet:
            pass
        with run.SigintWatch() as hit:
            signal.raise_signal(signal.SIGINT)
    finally:
        signal.signal(signal.SIGINT, old)
    assert (quiet.seen, hit.seen) == (False, True)
