"""cher_sweep.cli: what every command line shares (the one-line parser error; an output folder's check)."""

from __future__ import annotations

import os

import pytest

from cher_sweep.cli import ArgumentParser, folder_refusal, unwritable


def test_an_output_folder_is_checked_without_creating_it(tmp_path):
    (tmp_path / "f").write_text("mine")
    assert unwritable(tmp_path) is None
    assert unwritable(tmp_path / "new" / "deeper") is None and not (tmp_path / "new").exists()
    assert unwritable(tmp_path / "f") == "not a folder"
    assert unwritable(tmp_path / "f" / "sub") == f"{tmp_path / 'f'} is not a folder"


def test_every_command_refuses_a_folder_in_one_line(tmp_path):
    """cher_sweep.run's --storage, analysis' --out, export's --to and decide's folders all say this line."""
    (tmp_path / "f").write_text("mine")
    assert folder_refusal("--out", tmp_path / "new") is None
    assert folder_refusal("--out", tmp_path / "f") == (
        f"--out {tmp_path / 'f'}: not a folder; allowed: a folder this user can create or write")


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes any folder")
def test_a_folder_this_user_cannot_write_is_said_so(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        assert unwritable(ro) == "not writable"
        assert unwritable(ro / "sub") == f"cannot create it ({ro} is not writable)"
    finally:
        ro.chmod(0o700)


def test_a_bad_flag_is_one_line_with_a_near_miss(capsys):
    p = ArgumentParser(prog="cmd")
    p.add_argument("--seeds")
    with pytest.raises(SystemExit) as e:
        p.parse_args(["--seed", "5"])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert err == "error: cmd: unrecognized arguments: --seed 5; did you mean --seeds?; cmd --help lists its flags\n"
