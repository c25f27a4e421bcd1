"""The import directions of DESIGN's layout: config/schema/yamlutil/metrics/uri are the contract (stdlib only), the learner
never reaches Ray or the sweep layer, the sweep's spec stays light, and analysis reads only the contract."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CONTRACT = ("cher_sweep.config", "cher_sweep.schema", "cher_sweep.yamlutil", "cher_sweep.layout", "cher_sweep.cli",
            "cher_sweep.metrics", "cher_sweep.uri")


def _modules(folder: str) -> list[str]:
    out = []
    for p in sorted((ROOT / folder).rglob("*.py")):
        parts = p.relative_to(ROOT).with_suffix("").parts
        out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def _imported(path: Path) -> set[str]:
    """Absolute names of every module a file imports, relative imports resolved, lazy ones included."""
    parts = path.relative_to(ROOT).with_suffix("").parts
    pkg = list(parts[:-1]) if parts[-1] != "__init__" else list(parts[:-1])
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            base = pkg[: len(pkg) - node.level + 1] if node.level else []
            mod = ".".join(base + ([node.module] if node.module else []))
            names.add(mod)
            names |= {f"{mod}.{a.name}" for a in node.names}
    return names


def _fresh_import(modules: list[str]) -> set[str]:
    code = (f"import sys; [__import__(m) for m in {modules!r}]; "
            "print(' '.join(sorted(m for m in sys.modules if m.split('.')[0] in ('ray', 'torch', 'analysis') "
            "or m.startswith(('cher_sweep.sweep', 'cher_sweep.learner')))))")
    r = subprocess.run([sys.executable, "-W", "ignore", "-c", code], cwd=ROOT, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    return set(r.stdout.split())


def test_the_learner_never_imports_ray_or_the_sweep_layer():
    learner = _modules("cher_sweep/learner")
    assert len(learner) >= 12
    loaded = _fresh_import(learner)
    assert not {m for m in loaded if m.split(".")[0] in ("ray", "analysis") or m.startswith("cher_sweep.sweep")}
    for p in (ROOT / "cher_sweep/learner").rglob("*.py"):
        bad = {m for m in _imported(p) if m.split(".")[0] in ("ray", "analysis") or m.startswith("cher_sweep.sweep")}
        assert not bad, f"{p.relative_to(ROOT)} imports {sorted(bad)}"


def test_the_contract_is_stdlib_only():
    loaded = _fresh_import(list(CONTRACT))
    assert loaded == set(), loaded
    for m in CONTRACT:
        got = {n for n in _imported(ROOT / (m.replace(".", "/") + ".py")) if n.split(".")[0] in
               ("cher_sweep", "numpy", "torch", "ray", "pandas", "yaml")}
        inside = {f"{c}.{n}" for c in CONTRACT for n in dir(__import__(c, fromlist=["x"]))}
        assert got <= {"yaml"} | set(CONTRACT) | inside, (m, got)


def test_the_spec_layer_needs_neither_ray_nor_torch():
    loaded = _fresh_import(["cher_sweep.sweep.spec", "cher_sweep.sweep.plan"])
    assert not {m for m in loaded if m.split(".")[0] in ("ray", "torch")}, loaded


# decide trains through the `cher_sweep.run` command (analysis.plan_train), and a plan's specs are read with
# the sweep's spec reader (analysis.plan_specs; no Ray, no torch): the one door from analysis into the sweep layer.
SPEC_READER = "cher_sweep.sweep.spec"


@pytest.mark.parametrize("path", sorted((ROOT / "analysis").glob("*.py")), ids=lambda p: p.name)
def test_analysis_reads_only_the_contract_of_cher_sweep(path):
    used = {m for m in _imported(path) if m.startswith("cher_sweep")}
    allowed = {"cher_sweep", *CONTRACT} | {f"{c}.{n}" for c in CONTRACT for n in dir(__import__(c, fromlist=["x"]))}
    if path.name == "plan_specs.py":
        allowed |= {SPEC_READER, "cher_sweep.sweep"} | {f"{SPEC_READER}.{n}" for n in ("SpecError", "load_spec")}
    assert used <= allowed, f"{path.name} imports {sorted(used - allowed)}"


@pytest.mark.parametrize("path", sorted((ROOT / "cher_sweep").rglob("*.py")), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_nothing_in_cher_sweep_imports_analysis(path):
    """The sweep layer and the learner sit below analysis: no arrow runs back up (a former entry point that
    hands its command line over to an analysis command does so without importing it)."""
    bad = {m for m in _imported(path) if m.split(".")[0] == "analysis"}
    assert not bad, f"{path.relative_to(ROOT)} imports {sorted(bad)}"


def test_decide_loads_neither_ray_nor_torch():
    loaded = _fresh_import(["analysis.decide"])
    assert not {m for m in loaded if m.split(".")[0] in ("ray", "torch")}, loaded
    assert not {m for m in loaded if m.startswith("cher_sweep.sweep.") and m != SPEC_READER
                and m != "cher_sweep.sweep.seed_groups"}, loaded
