"""Every fault class on the CWRU drive-end bearing, as physics: envelope lines at the kinematic fault
frequencies with the right modulation sidebands, load-zone dependence, slip, determinism, bad input."""

from pathlib import Path

import numpy as np
import pytest

from generator import config
from generator.chain import machine
from generator.analysis import envelope_spectrum, kurtosis, peak_near, strongest_peak
from generator.errors import ConfigError
from generator.simulator import simulate

ROOT = Path(__file__).resolve().parents[1]
CONFIG = {"normal": "cwru_normal.toml", "outer_race": "cwru_outer_race.toml",
          "inner_race": "cwru_inner_race.toml", "ball": "cwru_ball.toml"}
BAND = (2000, 4500)  # the resonance band, as an analyst would demodulate


# The bearing these physics tests were written for: the shipped configs' bearing before its settings were
# fitted jointly with the machine to the 1797 rpm records (that fit carries the load zone by a rotating force
# of ~240 N over a small static load, which the machine-off records below would lack): a 300 N static load,
# a slight preload, 3 kg on the bearing, the paper's support damping, the 3.4 kHz sensor resonance.
BEARING = ("operating.radial_load_n=300", "model.clearance_um=-0.3", "model.mass_kg=3.0",
           "model.damping_ns_per_m=1500", "transfer.resonance_hz=3400", "transfer.resonance_damping_ratio=0.06")


def run(cls, *overrides, duration=1.0):
    # the bearing physics of the shipped configs without the machine around it (the machine's keys at their
    # defaults) and with the white 0.2 m/s^2 sensor floor they had before it
    cfg = config.load(ROOT / "configs" / CONFIG[cls], [*machine.off_overrides(), "signal.noise_rms=0.2", *BEARING,
                                                       f"signal.duration_s={duration}", *overrides])
    return simulate(cfg)


def envelope(record):
    y = record.signal[record.channels.index("y")].astype(float)
    return envelope_spectrum(y, record.fs_hz, band=BAND)


@pytest.fixture(scope="module")
def records():
    return {cls: run(cls) for cls in CONFIG}


def test_the_shipped_configs_are_the_cwru_drive_end_at_1797_rpm(records):
    for rec in records.values():
        assert rec.params["bearing"] == "cwru-6205-2rs" and rec.params["speed_rpm"] == 1797
        assert rec.fs_hz == 12000


@pytest.mark.parametrize("cls,line", [("outer_race", "bpfo"), ("inner_race", "bpfi"), ("ball", "2bsf")])
def test_strongest_envelope_line_is_the_kinematic_fault_frequency(records, cls, line):
    rec = records[cls]
    p = rec.params
    expected = {"bpfo": p["bpfo_hz"], "bpfi": p["bpfi_hz"], "2bsf": 2 * p["bsf_hz"]}[line]
    f, a = envelope(rec)
    peak_hz, _ = strongest_peak(f, a, 5, 600)
    assert abs(peak_hz - expected) <= 0.01 * expected, (peak_hz, expected)


def _line_to_background(f, a, f0, tol):
    _, amp = peak_near(f, a, f0, tol)
    sel = (f > 5) & (f < 600)
    return amp / np.median(a[sel])


def test_inner_race_line_has_shaft_frequency_sidebands(records):
    p = records["inner_race"].params
    f, a = envelope(records["inner_race"])
    for side in (-1, 1):
        assert _line_to_background(f, a, p["bpfi_hz"] + side * p["shaft_hz"], 1.0) > 10


def test_ball_line_has_cage_frequency_sidebands(records):
    p = records["ball"].params
    f, a = envelope(records["ball"])
    for side in (-1, 1):
        assert _line_to_background(f, a, 2 * p["bsf_hz"] + side * p["ftf_hz"], 0.8) > 10


def test_healthy_bearing_has_no_fault_lines(records):
    p = records["normal"].params
    f, a = envelope(records["normal"])
    for f0 in (p["bpfo_hz"], p["bpfi_hz"], 2 * p["bsf_hz"]):
        assert _line_to_background(f, a, f0, 1.0) < 5
    y = records["normal"].signal[1]
    assert abs(kurtosis(y) - 3) < 0.3  # Gaussian sensor noise only
    for cls in ("outer_race", "inner_race", "ball"):
        assert kurtosis(records[cls].signal[1]) > 6


def test_resonance_band_holds_the_energy_as_in_cwru(records):
    # CWRU drive-end records hold 78-98 % of their energy between 2 and 4 kHz
    for cls in ("outer_race", "inner_race", "ball"):
        y = records[cls].signal[1].astype(float)
        spec = np.abs(np.fft.rfft(y)) ** 2
        fr = np.fft.rfftfreq(len(y), 1 / 12000)
        frac = spec[(fr >= 2000) & (fr <= 4000)].sum() / spec.sum()
        assert 0.78 <= frac <= 0.99, (cls, frac)


def test_outer_race_defect_opposite_the_load_zone_is_much_weaker(records):
    at6 = run("outer_race", "signal.noise_rms=0")
    at12 = run("outer_race", "fault.position_deg=180", "signal.noise_rms=0")
    at3 = run("outer_race", "fault.position_deg=90", "signal.noise_rms=0")
    rms = {k: float(np.sqrt(np.sum(np.var(r.signal, axis=1)))) for k, r in (("6", at6), ("3", at3), ("12", at12))}
    assert rms["12"] < 0.3 * rms["6"]
    assert rms["12"] < rms["3"] < rms["6"]


def _line_width(rec, f0, harmonic):
    """Fraction of the envelope spectrum's energy around the k-th harmonic that lies within +-0.5 Hz."""
    f, a = envelope(rec)
    fk = harmonic * f0
    near = (f > fk - 0.06 * fk) & (f < fk + 0.06 * fk)
    core = (f > fk - 0.5) & (f < fk + 0.5)
    return float(np.sum(a[core] ** 2) / np.sum(a[near] ** 2))


def test_slip_smears_the_fault_lines_and_zero_slip_keeps_them_sharp():
    sharp = run("outer_race", "model.slip_percent=0", "signal.noise_rms=0", duration=2.0)
    slipping = run("outer_race", "model.slip_percent=2", "signal.noise_rms=0", duration=2.0)
    f0 = sharp.params["bpfo_hz"]
    for k in (2, 3):
        assert _line_width(sharp, f0, k) > 0.9
        assert _line_width(slipping, f0, k) < 0.6 * _line_width(sharp, f0, k)


def test_same_seed_same_bytes_with_slip_and_noise_and_other_seed_differs():
    a = run("ball", "seed=5", duration=0.2)
    b = run("ball", "seed=5", duration=0.2)
    c = run("ball", "seed=6", duration=0.2)
    assert a.signal.tobytes() == b.signal.tobytes()
    assert a.signal.tobytes() != c.signal.tobytes()


def test_compound_fault_shows_both_lines():
    rec = run("outer_race", "fault.type=outer_race+inner_race")
    assert rec.label == 4 and rec.params["fault_type"] == "outer_race+inner_race"
    f, a = envelope(rec)
    assert _line_to_background(f, a, rec.params["bpfo_hz"], 1.0) > 5
    assert _line_to_background(f, a, rec.params["bpfi_hz"], 1.0) > 5


@pytest.mark.parametrize("profile", [("operating.speed_profile=ramp", "operating.speed_end_rpm=1730"),
                                     ("operating.speed_profile=sine", "operating.fluctuation_percent=3",
                                      "operating.fluctuation_hz=2")])
def test_speed_profiles_move_the_fault_line_with_the_speed(profile):
    steady = run("outer_race", "model.slip_percent=0", duration=2.0)
    varying = run("outer_race", "model.slip_percent=0", *profile, duration=2.0)
    f0 = steady.params["bpfo_hz"]
    fs, as_ = envelope(steady)
    fv, av = envelope(varying)
    _, a_steady = peak_near(fs, as_, f0, 0.5)
    _, a_varying = peak_near(fv, av, f0, 0.5)
    assert a_varying < 0.5 * a_steady  # the line is spread over the speed range
    if "ramp" in profile[0]:
        # the mean BPFO over the ramp lies between the start and end speeds' BPFO
        fmid, _ = peak_near(fv, av, f0 * (1797 + 1730) / 2 / 1797, 2.5)
        assert f0 * 1730 / 1797 - 0.5 < fmid < f0 + 0.5


BAD = [
    (["fault.type=crack"], "fault.type = 'crack': must be 'none', or distinct ones of 'outer_race', 'inner_race', 'ball' joined by '+'"),
    (["fault.type=outer_race+outer_race"], "fault.type = 'outer_race+outer_race': must be 'none', or distinct"),
    (["fault.depth_mm=5"], "fault.depth_mm = 5 mm is deeper than physical"),
    (["model.slip_percent=12"], "model.slip_percent = 12: must be a number >= 0 and <= 10 %"),
    (["model.slip_percent=-1"], "model.slip_percent = -1: must be a number >= 0"),
    (["transfer.resonance_hz=60000"], "transfer.resonance_hz = 60000 Hz is above the Nyquist frequency"),
    (["fault.ball_index=9", "fault.type=ball"], "fault.ball_index = 9 is not a ball of a 9-ball bearing"),
    (["operating.speed_profile=ramp"], "operating.speed_end_rpm: required"),
    (["fault.ball_wander=-1"], "fault.ball_wander = -1: must be a number >= 0 and <= 20"),
]


@pytest.mark.parametrize("overrides,message", BAD, ids=[b[1][:30] for b in BAD])
def test_bad_input_is_a_clear_error(overrides, message):
    with pytest.raises(ConfigError) as err:
        simulate(config.load(ROOT / "configs/cwru_outer_race.toml", ["signal.duration_s=0.05", *overrides]))
    assert message in str(err.value) and "\n" not in str(err.value)


def test_background_mixing_and_its_errors(tmp_path):
    rng = np.random.default_rng(0)
    good = tmp_path / "bg.npz"
    np.savez(good, signal=rng.standard_normal(30000), fs_hz=12000.0)
    rec = run("outer_race", f"signal.background_file=\"{good}\"", "signal.background_scale=2",
              "signal.noise_rms=0", duration=0.5)
    ref = run("outer_race", "signal.noise_rms=0", duration=0.5)
    residual = rec.signal - ref.signal
    assert np.std(residual) == pytest.approx(2.0, rel=0.05)
    np.testing.assert_allclose(residual[0], residual[1], atol=1e-5)  # one row: mixed into both channels
    wrong_rate = tmp_path / "rate.npz"
    np.savez(wrong_rate, signal=rng.standard_normal(30000), fs_hz=48000.0)
    wrong_shape = tmp_path / "shape.npz"
    np.savez(wrong_shape, signal=rng.standard_normal((3, 30000)), fs_hz=12000.0)
    short = tmp_path / "short.npz"
    np.savez(short, signal=rng.standard_normal(100), fs_hz=12000.0)
    for path, message in ((wrong_rate, "is sampled at 48000 Hz, not signal.fs_hz = 12000 Hz"),
                          (wrong_shape, "has 3 channels; expected 1 or 2"),
                          (short, "has 100 samples, shorter than the record's 6000"),
                          (tmp_path / "missing.npz", "no such file")):
        with pytest.raises(ConfigError) as err:
            run("outer_race", f"signal.background_file=\"{path}\"", duration=0.5)
        assert str(err.value).startswith("signal.background_file: ") and message in str(err.value)


# --- spin-axis wander of a ball defect -------------------------------------------------------------

def test_ball_wander_track_follows_its_definition():
    from generator import simulator as sim

    cfg = config.load(ROOT / "configs" / "cwru_ball.toml", ["fault.ball_wander=2"])
    model = sim.prepare(cfg)
    track = sim.ball_track(model, 2 * np.pi * 30 * 2000)  # about 280,000 contact passages
    scale = track[:, 1]
    # u = 2 sin(theta) with theta mixing over the circle: contact (|u| < 1) a third of the time
    assert np.mean(scale > 0) == pytest.approx(1 / 3, abs=0.02)
    assert np.all((scale >= 0) & (scale <= 1))
    hit = scale > 0
    np.testing.assert_allclose(np.sin(track[hit, 0]), scale[hit] * np.sin(model.defects[0]["half"]), rtol=1e-12)
    again = sim.ball_track(sim.prepare(cfg), 2 * np.pi * 30 * 2000)
    other = sim.ball_track(sim.prepare(config.load(ROOT / "configs" / "cwru_ball.toml", ["fault.ball_wander=2", "seed=1"])),
                           2 * np.pi * 30 * 2000)
    assert np.array_equal(track, again) and not np.array_equal(track, other)
    for overrides in (["fault.ball_wander=0"], ["fault.ball_wander=2", "fault.type=inner_race"]):
        assert sim.ball_track(sim.prepare(config.load(ROOT / "configs" / "cwru_ball.toml", overrides)), 1e3).shape == (0, 2)


def test_ball_wander_breaks_the_periodic_ball_line():
    """With the track missing the pit two passages in three, the 2xBSF line is no longer periodic
    enough to stand out (as in most of CWRU's ball records), while the record still carries impacts."""
    from generator.analysis import fault_signature
    from generator.bearing import PRESETS

    fr = 1797 / 60
    lines = PRESETS["cwru-6205-2rs"].fault_frequencies(fr)
    fixed = run("ball")
    wander = run("ball", "fault.ball_wander=2")
    sig_fixed, snr_fixed = fault_signature(fixed.signal[1].astype(float), 12000.0, fr, lines)
    sig_wander, snr_wander = fault_signature(wander.signal[1].astype(float), 12000.0, fr, lines)
    assert sig_fixed == "ball" and snr_fixed["ball"] > 10
    assert sig_wander != "ball" and snr_wander["ball"] < snr_fixed["ball"] / 3
    assert kurtosis(wander.signal[1]) > kurtosis(fixed.signal[1])  # fewer, isolated impacts
