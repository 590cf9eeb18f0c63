"""``faultgen compare``: a simulated record beside a real CWRU record (issue: looks like real data)."""

import json

import pytest

from conftest import CONFIGS_DIR
from generator import cli


def faultgen(*args) -> int:
    return cli.main([str(a) for a in args])


@pytest.fixture(scope="module")
def sim_ball(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "ball.h5"
    assert faultgen("simulate", CONFIGS_DIR / "cwru_ball.toml", "--set", "signal.duration_s=1.0", "--out", out) == 0
    return out


def test_compare_prints_both_columns_and_writes_json_and_figure(sim_ball, cwru_dir, tmp_path, capsys):
    js, png = tmp_path / "cmp.json", tmp_path / "cmp.png"
    assert faultgen("compare", sim_ball, cwru_dir / "1797_B_28_DE12.npz", "--json", js, "--plot", png) == 0
    text = capsys.readouterr().out
    for row in ("rms (m/s^2)", "kurtosis", "energy 2-4 kHz", "envelope peak (Hz)", "2xBSF (Hz)", "signature"):
        assert row in text
    rep = json.loads(js.read_text())
    sim, real = rep["simulated"], rep["real"]
    assert rep["fs_hz"] == 12000
    # both records are CWRU drive-end ball faults at 1797 rpm: the same kinematic lines, both show a ball line
    assert sim["lines_hz"]["2xBSF"] == pytest.approx(real["lines_hz"]["2xBSF"], rel=1e-3)
    assert sim["signature"] == "ball" and real["signature"] == "ball"
    assert 0 < sim["rms"] and 0 < real["rms"] and sim["kurtosis"] > 3
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize("args, message", [
    (("missing.npz",), "no such CWRU record"),
    (("--record", "3"), "--record 3"),
    (("--sim-channel", "z"), "--sim-channel 'z'"),
])
def test_compare_errors_are_one_line(args, message, sim_ball, cwru_dir, tmp_path, capsys):
    real = cwru_dir / "1797_B_28_DE12.npz"
    if args[0] == "missing.npz":
        real, args = tmp_path / "missing.npz", ()
    assert faultgen("compare", sim_ball, real, *args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err, err


def test_compare_refuses_a_file_that_is_not_a_faultgen_record(cwru_dir, tmp_path, capsys):
    junk = tmp_path / "junk.h5"
    junk.write_bytes(b"not hdf5")
    assert faultgen("compare", junk, cwru_dir / "1797_B_28_DE12.npz") == 2
    assert "not a readable faultgen file" in capsys.readouterr().err
