"""Simulated lives: deterministic from (seed, index), labels consistent with the failure criterion,
the HDF5 file written atomically and read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from generator.errors import ConfigError
from generator.io.atomic import temp_files
from generator.life import degradation as dg
from generator.life import trajectory as tj

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "pronostia.toml"
# short lives (tens of snapshots of 20 ms) with PRONOSTIA's bearing and laws
FAST = {"signal.duration_s": 0.02, "degradation.initiation_life_factor": 0.0005,
        "degradation.growth_coefficient": 2.5e-3, "life.max_snapshots": 400}


@pytest.fixture(scope="module")
def spec():
    return tj.load_spec(CONFIG, FAST)


@pytest.fixture(scope="module")
def lives(spec):
    return tj.simulate_lives(spec, [0, 1, 2])


def test_pronostia_config():
    spec = tj.load_spec(CONFIG)
    assert spec.conditions == ((1800.0, 4000.0), (1650.0, 4200.0), (1500.0, 5000.0))
    assert spec.interval_s == 10.0 and spec.static["signal.duration_s"] == 0.1
    assert spec.static["signal.fs_hz"] == 25600 and spec.static["bearing.n_balls"] == 13
    assert spec.degradation.failure_peak_g == 20.0 and spec.degradation.dynamic_load_rating_n == 4000.0


def test_spec_refusals(tmp_path):
    with pytest.raises(ConfigError, match=r"life.nope: unknown \[life\] key"):
        tj.load_spec(CONFIG, {"life.nope": 1})
    with pytest.raises(ConfigError, match=r"\[static\] fault.size_mm: must be left out \(each life's defect state sets it\)"):
        tj.load_spec(CONFIG, {"fault.size_mm": 0.3})
    with pytest.raises(ConfigError, match=r"^degradation.paris_exponent = 0: must be a number >= 1 and <= 8$"):
        tj.load_spec(CONFIG, {"degradation.paris_exponent": 0})
    with pytest.raises(ConfigError, match=r"^signal.duration_s = 0.1: must be <= life.interval_s = 0.05 s"):
        tj.load_spec(CONFIG, {"life.interval_s": 0.05})
    bad = tmp_path / "bad.toml"
    bad.write_text("[sweep]\nx = 1\n")
    with pytest.raises(ConfigError, match=r"bad.toml: sweep: unknown section or key of a lives config \(did you mean 'seed'\?\)$"):
        tj.load_spec(bad)


def test_snapshot_overrides_map_the_state(spec):
    healthy = tj.snapshot_overrides(spec, dg.state_of(spec.degradation, 0.0), 1800.0, 4000.0, 7)
    assert healthy["fault.type"] == "none" and healthy["fault.size_mm"] == 0.0 and healthy["seed"] == 7
    assert "background.impact_rate_hz" not in healthy
    st = dg.state_of(spec.degradation, 2.0)
    ov = tj.snapshot_overrides(spec, st, 1650.0, 4200.0, 8)
    assert ov["fault.type"] == "outer_race" and ov["fault.size_mm"] == 2.0
    assert ov["fault.depth_mm"] == pytest.approx(st.depth_mm)
    assert ov["signal.noise_rms"] == pytest.approx(st.floor_rms_g * tj.G0)
    assert ov["background.impact_rate_hz"] == pytest.approx(st.debris_rate_hz)
    assert ov["model.clearance_um"] == pytest.approx(st.clearance_um)
    assert ov["operating.radial_load_n"] == 4200.0


def test_labels_follow_the_failure_criterion(spec, lives):
    deg = spec.degradation
    for life in lives:
        n = life.acc.shape[0]
        assert n >= 3
        peaks = np.abs(life.acc).max(axis=(1, 2))
        # the last snapshot meets the criterion, no earlier one does
        assert peaks[-1] > deg.failure_peak_g or life.spall_mm[-1] >= deg.failure_spall_mm
        assert np.all(peaks[:-1] <= deg.failure_peak_g) and np.all(life.spall_mm[:-1] < deg.failure_spall_mm)
        assert life.failed_by == ("peak" if peaks[-1] > deg.failure_peak_g else "spall")
        np.testing.assert_array_equal(life.t_s, np.arange(n) * spec.interval_s)
        np.testing.assert_array_equal(life.rul_s, life.life_s - life.t_s)
        assert life.rul_s[-1] == spec.interval_s
        # the spall appears once the revolutions pass the drawn initiation, then only grows
        revs = life.t_s * life.speed_rpm / 60.0
        n_init = life.initiation_s * life.speed_rpm / 60.0
        assert np.all((life.spall_mm > 0) == (revs > n_init))
        assert np.all(np.diff(life.spall_mm) >= 0)
        assert np.all(np.diff(life.stage) >= 0) and life.stage[-1] == 3 and np.all(life.stage[:-1] < 3)
        np.testing.assert_array_equal(life.stage[:-1] == 0, life.spall_mm[:-1] == 0)
        assert (life.speed_rpm, life.load_n) in spec.conditions
        assert life.acc.dtype == np.float32 and life.acc.shape[1:] == (2, 512)
        # the platform's 0.001 g steps
        np.testing.assert_allclose(life.acc * 1000, np.round(life.acc * 1000), atol=2e-3)


def test_deterministic_per_index(spec, lives):
    again = tj.simulate_life(spec, 1)
    assert again.acc.tobytes() == lives[1].acc.tobytes()
    np.testing.assert_array_equal(again.spall_mm, lives[1].spall_mm)
    assert lives[0].acc.shape != lives[1].acc.shape or lives[0].acc.tobytes() != lives[1].acc.tobytes()
    other_seed = tj.simulate_life(tj.load_spec(CONFIG, {**FAST, "seed": 5}), 1)
    assert other_seed.acc.shape != lives[1].acc.shape or other_seed.acc.tobytes() != lives[1].acc.tobytes()


@pytest.mark.slow
def test_same_lives_on_two_workers(spec, lives):
    two = tj.simulate_lives(spec, [0, 1, 2], jobs=2)
    for a, b in zip(lives, two):
        assert a.acc.tobytes() == b.acc.tobytes() and a.index == b.index
        np.testing.assert_array_equal(a.seeds, b.seeds)


def test_write_and_read_lives(tmp_path, spec, lives):
    out = tj.write_lives(tmp_path / "lives.h5", spec, lives=lives)
    assert temp_files(tmp_path) == []
    data = tj.read_lives(out)
    assert data["signal"].tobytes() == np.concatenate([x.acc for x in lives]).tobytes()
    lab = data["labels"]
    np.testing.assert_array_equal(lab["trajectory"], np.concatenate([np.full(x.acc.shape[0], x.index) for x in lives]))
    np.testing.assert_array_equal(lab["rul_s"], np.concatenate([x.rul_s for x in lives]))
    np.testing.assert_array_equal(lab["spall_mm"], np.concatenate([x.spall_mm for x in lives]))
    assert data["spec"]["seed"] == spec.seed and data["fs_hz"] == 25600.0
    runs = tj.runs_from_file(out)
    assert [r.run_id for r in runs] == ["life00000", "life00001", "life00002"]
    assert runs[2].life_s == lives[2].life_s
    # a file of another kind is refused in one line
    import h5py

    with h5py.File(tmp_path / "other.h5", "w") as f:
        f.attrs["file_type"] = "faultgen-records"
    with pytest.raises(ConfigError, match="not a file of simulated lives"):
        tj.read_lives(tmp_path / "other.h5")
