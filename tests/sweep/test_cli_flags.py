"""Every command-line interface refuses abbreviated flags (argparse's allow_abbrev): `floor --seed 5`
must not run as `--seeds 5`. The CLIs are found by scanning the source for ArgumentParser, so a new
one is checked too; each is run as __main__ up to its parse_args, which hands over its parser."""

from __future__ import annotations

import argparse
import re
import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CLIS = sorted(str(p.relative_to(ROOT)) for d in ("cher_sweep", "analysis", "bench") for p in (ROOT / d).rglob("*.py")
              if re.search(r"(?<!class )ArgumentParser\(", p.read_text()))


class _Parsed(Exception):
    def __init__(self, parser: argparse.ArgumentParser):
        self.parser = parser


def _parser_of(path: str, monkeypatch) -> argparse.ArgumentParser:
    def hand_over(self, args=None, namespace=None):
        raise _Parsed(self)

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", hand_over)
    monkeypatch.setattr(sys, "path", [str(ROOT / Path(path).parent), *sys.path])  # bench scripts add to it
    monkeypatch.setattr(sys, "argv", [path])
    with pytest.raises(_Parsed) as got:
        if path.startswith("bench/"):
            runpy.run_path(str(ROOT / path), run_name="__main__")
        else:
            module = path[:-3].replace("/", ".").removesuffix(".__main__")
            runpy.run_module(module, run_name="__main__", alter_sys=False)
    return got.value.parser


def _abbreviation(parser: argparse.ArgumentParser) -> str:
    """The shortest unambiguous prefix of one of the parser's long flags that is not itself a flag."""
    flags = [s for a in parser._actions for s in a.option_strings if s.startswith("--") and s != "--help"]
    for flag in sorted(flags, key=len, reverse=True):
        for n in range(3, len(flag)):
            prefix = flag[:n]
            if prefix not in flags and [f for f in flags if f.startswith(prefix)] == [flag]:
                return prefix
    pytest.skip("no long flag to abbreviate")


def test_every_cli_is_found():
    assert {"cher_sweep/sweep/run.py", "cher_sweep/learner/train.py", "cher_sweep/learner/floor.py", "analysis/__main__.py",
            "analysis/claims.py", "bench/throughput.py"} <= set(CLIS)


@pytest.mark.filterwarnings("ignore:.*found in sys.modules:RuntimeWarning")  # runpy on an imported module
@pytest.mark.parametrize("path", CLIS)
def test_cli_refuses_an_abbreviated_flag(path, monkeypatch):
    parser = _parser_of(path, monkeypatch)
    abbrev = _abbreviation(parser)
    # Positionals get a stand-in value, so that only the flag can make the parse fail.
    positionals = [str(a.choices[0]) if a.choices else "x" for a in parser._actions
                   if not a.option_strings and a.nargs not in ("?", "*")]
    # So do required flags (`export --to`), given whole.
    required = [s for a in parser._actions if a.option_strings and a.required for s in (a.option_strings[0], "x")]
    assert not parser.allow_abbrev
    _ns, extra = parser.parse_known_args([*positionals, *required, abbrev])
    assert extra == [abbrev], f"{path}: {abbrev} was taken as a flag"


@pytest.mark.filterwarnings("ignore:.*found in sys.modules:RuntimeWarning")
@pytest.mark.parametrize("path", [c for c in CLIS if not c.startswith("bench/")])  # the commands users run
def test_a_cli_mistake_is_one_line_naming_help(path, monkeypatch, capsys):
    """argparse's usage block stays out: the error, a did-you-mean for a near miss, and --help, in one line."""
    parser = _parser_of(path, monkeypatch)
    monkeypatch.undo()
    flags = [s for a in parser._actions for s in a.option_strings if s.startswith("--") and s != "--help"]
    if not flags:
        pytest.skip("no long flag")
    near = flags[0][:-1] + ("x" if flags[0][-1] != "x" else "y")  # one letter off a real flag
    positionals = [str(a.choices[0]) if a.choices else "x" for a in parser._actions
                   if not a.option_strings and a.nargs not in ("?", "*")]
    with pytest.raises(SystemExit) as e:
        parser.parse_args([*positionals, near, "1"])
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.count("\n") == 1 and "usage:" not in err, err
    assert err.startswith(f"error: {parser.prog}: ") and f"{parser.prog} --help" in err, err
    if len(flags[0]) > 6:
        assert f"did you mean {flags[0]}?" in err, err


@pytest.mark.filterwarnings("ignore:.*found in sys.modules:RuntimeWarning")
@pytest.mark.parametrize("path", [c for c in CLIS if not c.startswith("bench/")])
def test_the_docs_name_every_flag(path, monkeypatch):
    """Each flag of a user-facing command is named in the README or docs/ beside its command's name."""
    parser = _parser_of(path, monkeypatch)
    docs = [p.read_text() for p in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]]
    command = parser.prog.removeprefix("python -m ")
    about = [d for d in docs if command in d]
    assert about, f"no doc names {command}"
    flags = [s for a in parser._actions for s in a.option_strings if s.startswith("--") and s != "--help"]
    missing = [f for f in flags if not any(re.search(rf"{re.escape(f)}(?![\w-])", d) for d in about)]
    assert not missing, f"{command}: {missing} are named in no doc that names the command"
