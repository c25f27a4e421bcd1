"""`python -m analysis` on storage URIs (file:// and a real S3 server, moto's, on loopback), and the
loopback rule of cher_sweep.run (RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER for a local or loopback Ray only)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pyarrow.fs as pafs
import pytest

from analysis import load_sweeps
from analysis.synthetic import make_sweep, paper_like
from cher_sweep.sweep import run
from conftest import BUCKET  # the s3 fixture is conftest's too

ROOT = Path(__file__).resolve().parents[2]
def _sweep_with_bulk(tmp_path: Path) -> Path:
    sw = Path(make_sweep(tmp_path / "local", "fr", paper_like(methods=("her", "cher")), epochs=4))
    trial = next(d for d in sw.iterdir() if (d / "curves.csv").exists())
    (trial / "checkpoint_000003").mkdir()
    (trial / "checkpoint_000003" / "state.pt").write_bytes(b"x" * 1000)
    (trial / "replay").mkdir()
    (trial / "replay" / "s0-e0001-abc.chunk").write_bytes(b"x" * 1000)
    return sw


def _same_frames(a: pd.DataFrame, b: pd.DataFrame) -> None:
    pd.testing.assert_frame_equal(a.drop(columns="trial_dir"), b.drop(columns="trial_dir"))


def test_analysis_reads_a_file_uri_like_the_folder(tmp_path):
    sw = _sweep_with_bulk(tmp_path)
    cache = tmp_path / "cache"
    res = load_sweeps([sw.as_uri()], cache=cache)
    _same_frames(res.frame, load_sweeps([sw]).frame)
    copied = {p.name for p in cache.rglob("*")}
    assert "curves.csv" in copied and "sweep.json" in copied
    assert not copied & {"state.pt", "s0-e0001-abc.chunk"}  # the bulk stays in storage


def test_python_m_analysis_reads_s3(tmp_path, s3):
    sw = _sweep_with_bulk(tmp_path)
    pafs.copy_files(str(sw), f"{BUCKET}/sweeps/fr", source_filesystem=pafs.LocalFileSystem(), destination_filesystem=s3)
    res = load_sweeps(f"s3://{BUCKET}/sweeps/fr")
    _same_frames(res.frame, load_sweeps([sw]).frame)
    r = subprocess.run([sys.executable, "-m", "analysis", f"s3://{BUCKET}/sweeps", "--tables-only", "--format", "md",
                        "--out", str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "## fr" in r.stdout and "CHER" in r.stdout and (tmp_path / "out" / "fr" / "main.md").exists()
    r = subprocess.run([sys.executable, "-m", "analysis", f"s3://{BUCKET}/nothing-here"], cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.startswith(f"error: s3://{BUCKET}/nothing-here: "), r.stderr


@pytest.mark.parametrize("address, loopback", [
    (None, True), ("127.0.0.1:6379", True), ("ray://127.0.0.1:10001", True), ("localhost:6379", True),
    ("[::1]:6379", True), ("10.1.2.3:6379", False), ("ray://head.example:10001", False), ("auto", False)])
@pytest.mark.parametrize("via", ["--address", "RAY_ADDRESS"])
def test_loopback_variable_only_for_a_local_or_loopback_ray(monkeypatch, capsys, address, loopback, via):
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.delenv(run.LOOPBACK_VAR, raising=False)
    if via == "RAY_ADDRESS" and address is not None:
        monkeypatch.setenv("RAY_ADDRESS", address)
        address = None
    run._loopback_if_local(address)
    assert os.environ.get(run.LOOPBACK_VAR) == ("0" if loopback else None)
    if not loopback:  # set by hand for a remote cluster: kept, with a warning
        monkeypatch.setenv(run.LOOPBACK_VAR, "0")
        run._loopback_if_local(address)
        assert "advertises 127.0.0.1" in capsys.readouterr().err


@pytest.mark.skipif(shutil.which("make") is None, reason="no make")
def test_make_ablation_passes_storage_through():
    r = subprocess.run(["make", "-n", "ablation", "STORAGE=s3://b/p", "SCALE=smoke"], cwd=ROOT,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "--storage s3://b/p" in r.stdout and "-m analysis s3://b/p/$s" in r.stdout
    assert "RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER" not in r.stdout


# --------------------------------------------------------------------------------------
# URIs with a query and with credentials (cher_sweep.uri)


@pytest.mark.parametrize("root, want", [
    ("s3://b/sweeps?endpoint_override=127.0.0.1:5077&scheme=http",
     "s3://b/sweeps/x/sweep.json?endpoint_override=127.0.0.1:5077&scheme=http"),
    ("s3://b/sweeps/?region=eu-west-1", "s3://b/sweeps/x/sweep.json?region=eu-west-1"),
    ("gs://b/p", "gs://b/p/x/sweep.json"),
    ("/tmp/odd?name", "/tmp/odd?name/x/sweep.json"),  # a local path: '?' is part of a file name
])
def test_join_keeps_the_query_after_the_path(root, want):
    from cher_sweep.sweep import storage as S
    from cher_sweep.uri import join
    assert join(S.experiment_path(S.resolve_storage(root), "x"), "sweep.json") == want


@pytest.mark.parametrize("text, want", [
    ("s3://KEY:SECRET@bucket/sweeps/x", "s3://***@bucket/sweeps/x"),
    ("s3://KEY:se/cr+et@bucket/p?scheme=http", "s3://***@bucket/p?scheme=http"),  # an unencoded '/' in the secret
    ("s3://b/p?access_key=AK&secret_key=SK&session_token=T&scheme=http",
     "s3://b/p?access_key=***&secret_key=***&session_token=***&scheme=http"),
    ("error: s3://K:S@b/x already holds a sweep; pass --resume", "error: s3://***@b/x already holds a sweep; pass --resume"),
    ("s3://bucket/p?endpoint_override=127.0.0.1:5077", "s3://bucket/p?endpoint_override=127.0.0.1:5077"),
    ("/tmp/me@host/results", "/tmp/me@host/results"),
])
def test_redact(text, want):
    from cher_sweep.uri import has_credentials, redact
    assert redact(text) == want
    assert has_credentials(text) == (text != want)


def test_resume_command_is_quoted_and_redacted():
    a = run._parser().parse_args(["my spec.yaml", "--storage", "s3://K:S@b/p?endpoint_override=h:1&scheme=http"])
    assert run.resume_command(a) == ("python -m cher_sweep.run 'my spec.yaml' --resume "
                                     "--storage 's3://***@b/p?endpoint_override=h:1&scheme=http'")


def test_query_uri_and_credentials_on_s3(tmp_path, s3, capsys):
    """A storage URI with a query (endpoint and scheme, as pyarrow reads them) and credentials in it:
    files land under the sweep's path, and neither sweep.json nor the console shows the secret."""
    from cher_sweep.sweep import storage as S
    from cher_sweep.sweep.spec import load_spec
    port = os.environ["AWS_ENDPOINT_URL"].rsplit(":", 1)[1]
    uri = f"s3://testing:SECRET123@{BUCKET}/sweeps?endpoint_override=127.0.0.1:{port}&scheme=http"
    spec_file = tmp_path / "q.yaml"
    spec_file.write_text("name: q\nscale: smoke\nbase: {env: FetchReach-v4, method: her}\n")
    spec = load_spec(spec_file)
    storage = S.resolve_storage(uri)
    exp = S.experiment_path(storage, "q")
    S.prepare_new(exp, overwrite=False)
    S.write_sweep_json(spec, storage)
    assert s3.get_file_info(f"{BUCKET}/sweeps/q/sweep.json").type == pafs.FileType.File
    with s3.open_input_stream(f"{BUCKET}/sweeps/q/sweep.json") as f:
        assert b"SECRET123" not in f.read()
    assert S.holds_sweep(exp)
    # The driver refuses the folder (it holds a sweep) before Ray starts, and says so without the secret.
    rc = run.main([str(spec_file), "--storage", uri])
    err = capsys.readouterr().err
    assert rc == 2 and "SECRET123" not in err, err
    assert f"s3://***@{BUCKET}/sweeps/q?endpoint_override=127.0.0.1:{port}&scheme=http" in err, err
    assert "credentials in a storage URI" in err


@pytest.mark.parametrize("uri, shown", [
    # a raw "/" in the secret: pyarrow's syntax error quotes the URI whole
    ("s3://AK:Se/cret@bucket/sweeps", "s3://***@bucket/sweeps"),
    # a query key pyarrow does not know (a typo, or the access_key form it rejects)
    ("s3://bucket/sweeps?endpoint_overide=127.0.0.1:1", "endpoint_overide"),
    ("s3://bucket/sweeps?access_key=AK&secret_key=Se/cret", "secret_key=***"),
])
def test_a_storage_uri_pyarrow_refuses_is_one_redacted_line(tmp_path, capsys, uri, shown):
    spec_file = tmp_path / "q.yaml"
    spec_file.write_text("name: q\nscale: smoke\nbase: {env: FetchReach-v4, method: her}\n")
    for flags in ([], ["--resume"], ["--overwrite"]):
        rc = run.main([str(spec_file), "--storage", uri, *flags])
        err = capsys.readouterr().err
        assert rc == 2, err
        assert err.count("\n") == 1 and err.startswith("error: --storage "), err
        assert "Se/cret" not in err and shown in err, err


def test_the_credentials_form_docs_cluster_documents_opens():
    """docs/cluster.md: user info with a percent-encoded "/" is the one credentials form pyarrow opens."""
    from cher_sweep.sweep import storage as S
    doc = (ROOT / "docs" / "cluster.md").read_text()
    assert "`s3://KEY:SECRET@bucket/…`" in doc and "%2F" in doc
    fs, path = S._fs("s3://AK:Se%2Fcret@bucket/sweeps?endpoint_override=127.0.0.1:1&scheme=http")
    assert isinstance(fs, pafs.S3FileSystem) and path == "bucket/sweeps"
    with pytest.raises(S.BadStorage):
        S._fs("s3://bucket/sweeps?access_key=AK&secret_key=SK")
