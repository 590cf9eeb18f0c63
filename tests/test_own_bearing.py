"""A bearing of the user's own (a ``[bearing]`` table of dimensions, no preset): it gives the geometry the
kinematics need or is refused naming the missing key; what may be derived (the pitch diameter from the bore
and the outside diameter) is derived and said; nothing is borrowed from a preset."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from generator import config
from generator.bearing import PRESETS, resolve_bearing
from generator.errors import ConfigError
from generator.realdata.index import resolve_bearing as bearing_cell

ROOT = Path(__file__).resolve().parents[1]


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def test_a_bearing_file_without_its_pitch_diameter_is_refused_naming_the_key(tmp_path):
    write(tmp_path / "b.toml", "[bearing]\nn_balls = 8\nball_diameter_mm = 10.0\nouter_diameter_mm = 62.0\n")
    with pytest.raises(ConfigError, match=r"^--bearing: bearing file b\.toml: bearing\.pitch_diameter_mm missing: "
                                          r".*bearing\.bore_diameter_mm and bearing\.outer_diameter_mm"):
        bearing_cell("b.toml", tmp_path, "--bearing")


@pytest.mark.parametrize("missing", ["n_balls", "ball_diameter_mm"])
def test_a_bearing_of_its_own_without_balls_is_refused(tmp_path, missing):
    keys = {"n_balls": "8", "ball_diameter_mm": "10.0", "pitch_diameter_mm": "44.0", "outer_diameter_mm": "62.0"}
    del keys[missing]
    write(tmp_path / "b.toml", "[bearing]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items()))
    with pytest.raises(ConfigError, match=rf"bearing\.{missing} missing"):
        bearing_cell("b.toml", tmp_path, "--bearing")


def test_the_pitch_diameter_is_derived_from_the_bore_and_said_in_one_line(tmp_path):
    write(tmp_path / "b.toml", "[bearing]\nn_balls = 8\nball_diameter_mm = 10.0\nouter_diameter_mm = 62.0\n"
                               "bore_diameter_mm = 30\n")
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        b = bearing_cell("b.toml", tmp_path, "--bearing")
    assert b.pitch_diameter_mm == 46.0 and b.inner_diameter_mm == 30.0 and b.outer_diameter_mm == 62.0
    # the kinematics of the derived pitch circle, not of a preset's: BPFO = N/2 f_r (1 - D_r/d_m)
    assert b.fault_frequencies(25.0)["bpfo_hz"] == pytest.approx(8 / 2 * 25.0 * (1 - 10.0 / 46.0), rel=1e-12)
    lines = [str(w.message) for w in said]
    assert lines == ["bearing file b.toml: pitch diameter 46 mm, derived as (bore 30 + outside diameter 62) / 2 "
                     "(give bearing.pitch_diameter_mm where the data sheet has it)"]


def test_a_bearing_of_its_own_borrows_no_bore_from_a_preset():
    b = resolve_bearing(config.build({"bearing": {"n_balls": 8, "ball_diameter_mm": 10.0, "pitch_diameter_mm": 44.0,
                                                  "outer_diameter_mm": 62.0}}))
    assert b.inner_diameter_mm == pytest.approx(2 * 44.0 - 62.0)  # not the default preset's 25 mm
    given = resolve_bearing(config.build({"bearing": {"n_balls": 8, "ball_diameter_mm": 10.0,
                                                      "pitch_diameter_mm": 44.0, "outer_diameter_mm": 62.0,
                                                      "bore_diameter_mm": 27.0}}))
    assert given.inner_diameter_mm == 27.0


def test_a_preset_modified_keeps_the_preset_s_other_dimensions():
    b = resolve_bearing(config.build({"bearing": {"preset": "cwru-6203-2rs", "n_balls": 10}}))
    base = PRESETS["cwru-6203-2rs"]
    assert (b.n_balls, b.pitch_diameter_mm, b.inner_diameter_mm) == (10, base.pitch_diameter_mm, base.inner_diameter_mm)


def test_a_one_record_config_without_its_pitch_diameter_is_refused(tmp_path):
    path = write(tmp_path / "m.toml", "[bearing]\nn_balls = 8\nball_diameter_mm = 10.0\n")
    with pytest.raises(ConfigError, match=r"^bearing\.pitch_diameter_mm missing"):
        config.load(path)


def test_the_bore_key_leaves_the_hash_and_columns_of_a_config_that_does_not_set_it():
    cfg = config.build({"bearing": {"preset": "cwru-6205-2rs"}})
    assert "bore_diameter_mm" not in json.loads(config.to_json(cfg))["bearing"]
    with_bore = config.build({"bearing": {"preset": "cwru-6205-2rs", "bore_diameter_mm": 25.0}})
    assert json.loads(config.to_json(with_bore))["bearing"]["bore_diameter_mm"] == 25.0


def test_a_sweep_config_cannot_sweep_the_bore(tmp_path):
    from generator.corpus.spec import load_spec

    path = write(tmp_path / "s.toml", 'name = "s"\n[static]\nbearing.preset = "cwru-6205-2rs"\n'
                                      "[sweep]\nbearing.bore_diameter_mm = [24.0, 25.0]\n")
    with pytest.raises(ConfigError, match=r"bearing\.bore_diameter_mm.*set it in \[static\]"):
        load_spec(path)


def test_init_writes_the_bore_of_the_user_s_bearing(tmp_path):
    from generator.machine_setup import MachineSetup

    b = bearing_cell(str(write(tmp_path / "b.toml", "[bearing]\nn_balls = 8\nball_diameter_mm = 10.0\n"
                                                    "pitch_diameter_mm = 44\nouter_diameter_mm = 62.0\n"
                                                    "bore_diameter_mm = 27\n")), tmp_path, "--bearing")
    setup = type("Setup", (), {"bearing_spec": "b.toml", "bearing": b, "fs_hz": 1.0, "duration_s": 1.0,
                               "line_hz": 60.0})()
    static = MachineSetup.static(setup)
    assert static["bearing.bore_diameter_mm"] == 27.0 and static["bearing.pitch_diameter_mm"] == 44.0
