"""Degradation laws against their closed forms: ISO 281 L10 and a1, Paris-type spall growth."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from generator.errors import ConfigError
from generator.life import degradation as dg
from generator.life import runs

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "pronostia.toml"


def test_l10_scaling():
    assert dg.l10_revolutions(4000, 4000) == pytest.approx(1e6)
    assert dg.l10_revolutions(4000, 2000) == pytest.approx(8e6)          # (C/P)^3
    assert dg.l10_revolutions(4000, 2000, 10 / 3) == pytest.approx(2 ** (10 / 3) * 1e6)
    # PRONOSTIA condition 1 (C = P = 4000 N, 1800 rpm): 10^6 revolutions at 30 rev/s
    assert dg.l10_seconds(4000, 4000, 1800) == pytest.approx(1e6 / 30)
    with pytest.raises(ConfigError, match="C > 0 and P > 0"):
        dg.l10_revolutions(4000, 0)


def test_iso281_reliability_factor_table():
    # ISO 281:2007's a1 table: 90 % 1, 95 % 0.64, 96 % 0.55, 97 % 0.47, 98 % 0.37, 99 % 0.25
    r = [0.90, 0.95, 0.96, 0.97, 0.98, 0.99]
    np.testing.assert_allclose(dg.reliability_factor(r), [1.0, 0.64, 0.55, 0.47, 0.37, 0.25], atol=0.006)


def test_initiation_draw_follows_the_life_law():
    deg = dg.Degradation(initiation_life_factor=1.0)
    rng = np.random.default_rng(1)
    n = np.array([dg.initiation_revolutions(deg, 4000.0, rng) for _ in range(20000)])
    l10 = dg.l10_revolutions(4000, 4000)
    assert np.mean(n < l10) == pytest.approx(0.10, abs=0.006)            # L10: 10 % fail before it
    assert n.min() >= 0.05 * l10                                         # ISO's minimum life 0.05 L10
    assert np.mean(n < dg.reliability_factor(0.5) * l10) == pytest.approx(0.5, abs=0.012)  # the median


@pytest.mark.parametrize("m", [2.0, 3.0, 4.0, 2.5])
def test_spall_growth_closed_form_against_ode(m):
    a0, rate, n_end = 0.1, 1e-4, 2000.0
    sol = solve_ivp(lambda n, a: rate * a ** (m / 2), (0, n_end), [a0], rtol=1e-10, atol=1e-12, dense_output=True)
    for n in (0.0, 500.0, 1500.0, n_end):
        assert dg.spall_after(a0, n, rate, m) == pytest.approx(float(sol.sol(n)[0]), rel=1e-7)


def test_spall_growth_special_cases():
    assert dg.spall_after(0.2, 1000.0, 1e-3, 2.0) == pytest.approx(0.2 * math.e)      # exponential
    assert dg.spall_after(0.1, 5000.0, 1e-3, 4.0) == pytest.approx(0.1 / (1 - 1e-3 * 0.1 * 5000))  # a0/(1 - B a0 N)
    assert dg.spall_after(0.1, 20000.0, 1e-3, 4.0) == math.inf                         # past the blow-up at 10^4
    for m in (2.0, 3.0, 4.0):
        n = dg.revolutions_to_size(0.1, 2.0, 1e-3, m)
        assert dg.spall_after(0.1, n, 1e-3, m) == pytest.approx(2.0)
        # composition: two intervals = one
        a = dg.spall_after(dg.spall_after(0.1, 0.3 * n, 1e-3, m), 0.5 * n, 1e-3, m)
        assert a == pytest.approx(dg.spall_after(0.1, 0.8 * n, 1e-3, m))


def test_growth_rate_hertz_load_scaling():
    deg = dg.Degradation(paris_exponent=3.0)
    assert dg.growth_rate(deg, 8000.0) / dg.growth_rate(deg, 4000.0) == pytest.approx(2.0)  # 2^(m/3), m = 3
    assert dg.growth_rate(deg, deg.dynamic_load_rating_n) == deg.growth_coefficient


def test_stepped_growth_equals_closed_form_without_noise():
    deg = dg.Degradation(growth_rate_sigma=0.0, growth_step_sigma=0.0)
    g = dg.SpallGrowth(deg, 4000.0, np.random.default_rng(0))
    step = 300.0  # revolutions per snapshot interval (10 s at 1800 rpm)
    a = 0.0
    k = 0
    while a < deg.failure_spall_mm and k < 100000:
        a = g.advance(step)
        k += 1
        n_since = k * step - g.n_init
        if a and a < deg.failure_spall_mm:
            assert a == pytest.approx(dg.spall_after(deg.initial_spall_mm, n_since, g.rate, deg.paris_exponent))
        if n_since <= 0:
            assert a == 0.0
    assert a == deg.failure_spall_mm
    expect = g.n_init + dg.revolutions_to_size(deg.initial_spall_mm, deg.failure_spall_mm, g.rate, deg.paris_exponent)
    assert (k - 1) * step < expect <= k * step


def test_state_and_parameters():
    deg = dg.Degradation()
    s = dg.state_of(deg, 1.0)
    assert s.depth_mm == pytest.approx(min(deg.depth_ratio, deg.max_depth_mm))
    assert dg.state_of(deg, 10.0).depth_mm == deg.max_depth_mm
    assert s.floor_rms_g == pytest.approx(deg.floor_rms_g + deg.roughness_g_per_mm)
    assert not dg.state_of(deg, 0.0).initiated
    with pytest.raises(ConfigError, match=r"^degradation.paris_exponent = 0.5: must be a number >= 1 and <= 8$"):
        dg.Degradation(paris_exponent=0.5)
    with pytest.raises(ConfigError, match=r"^degradation.nope: unknown degradation key \("):
        deg.replace(nope=1)
    assert dg.Degradation.from_mapping({"degradation.paris_exponent": 3}).paris_exponent == 3.0
    with pytest.raises(ConfigError, match="initial_spall_mm = 2.0: must be below degradation.failure_spall_mm = 1.5 mm"):
        dg.Degradation(initial_spall_mm=2.0, failure_spall_mm=1.5)
    text = dg.describe()
    assert "degradation.life_exponent = 3" in text and "ISO 281" in text
    assert len(text.splitlines()) == len(deg.to_dict())


def test_lognormal_initiation_against_its_distribution():
    # initiation_log_sigma s > 0: N = f a1(0.5) exp(s z) L10, z standard normal; P(N < x) = Phi(ln(x / median) / s)
    from scipy.stats import norm

    deg = dg.Degradation(initiation_life_factor=0.1, initiation_log_sigma=0.5)
    rng = np.random.default_rng(2)
    n = np.array([dg.initiation_revolutions(deg, 4000.0, rng) for _ in range(20000)])
    median = 0.1 * float(dg.reliability_factor(0.5)) * dg.l10_revolutions(4000, 4000)
    for x in (0.5 * median, median, 1.5 * median, 3.0 * median):
        assert np.mean(n < x) == pytest.approx(norm.cdf(math.log(x / median) / 0.5), abs=0.01)
    assert np.std(np.log(n)) == pytest.approx(0.5, rel=0.03)
    # the factor of reliability R: exp(s z) with z the normal quantile of 1 - R; s = 0 is ISO 281's a1
    assert dg.initiation_factor(deg, 0.5) == pytest.approx(median / dg.l10_revolutions(4000, 4000))
    assert dg.initiation_factor(deg, 0.9) == pytest.approx(0.1 * float(dg.reliability_factor(0.5))
                                                           * math.exp(0.5 * norm.ppf(0.1)))
    iso = dg.Degradation(initiation_life_factor=0.1)
    assert dg.initiation_factor(iso, 0.97) == pytest.approx(0.1 * float(dg.reliability_factor(0.97)))


def test_floor_band_splits_the_floor_mean_square():
    from generator.life import trajectory as tj

    spec = tj.load_spec(CONFIG,
                        {"degradation.floor_band_fraction": 0.0})
    state = dg.state_of(spec.degradation, 1.0)
    white = tj.snapshot_overrides(spec, state, 1800.0, 4000.0, 1)
    assert white["signal.noise_rms"] == state.floor_rms_g * tj.G0 and "background.band_rms" not in white
    spec = tj.load_spec(CONFIG,
                        {"degradation.floor_band_fraction": 0.3, "degradation.floor_band_hz": 5000.0})
    ov = tj.snapshot_overrides(spec, state, 1800.0, 4000.0, 1)
    floor = state.floor_rms_g * tj.G0
    assert ov["signal.noise_rms"] ** 2 + ov["background.band_rms"] ** 2 == pytest.approx(floor ** 2)
    assert ov["background.band_rms"] ** 2 == pytest.approx(0.3 * (state.floor_rms_g * tj.G0) ** 2)
    assert ov["background.band_hz"] == 5000.0
    taken = tj.load_spec(CONFIG,
                         {"degradation.floor_band_fraction": 0.3, "background.band_rms": 1.0})
    with pytest.raises(ConfigError, match=r"\[static\] background.band_rms: set by the life's floor"):
        tj.snapshot_overrides(taken, state, 1800.0, 4000.0, 1)


def test_floor_band_energies_of_simulated_snapshots():
    # a healthy snapshot is its floor: half the mean square white (each band its share of 0-12.8 kHz), half
    # flat over 2-6 kHz (a quarter of it in 1-3 kHz, three quarters in 3-6 kHz)
    from generator.config import build
    from generator.life import features as ft
    from generator.life import trajectory as tj
    from generator.simulator import simulate

    spec = tj.load_spec(CONFIG,
                        {"degradation.floor_band_fraction": 0.5, "degradation.floor_band_hz": 4000.0,
                         "degradation.floor_band_width_hz": 4000.0})
    state = dg.state_of(spec.degradation, 0.0)
    x = np.stack([np.asarray(simulate(build(None, tj.snapshot_overrides(spec, state, 1800.0, 4000.0, k))).signal)
                  for k in range(8)]) / tj.G0
    e = np.mean(ft.band_rms(x, 25600.0) ** 2, axis=(0, 1))
    nyq = 12800.0
    expect = 0.5 * np.array([1000, 2000, 3000, 6800]) / nyq + 0.5 * np.array([0.0, 0.25, 0.75, 0.0])
    np.testing.assert_allclose(e / e.sum(), expect, atol=0.02)
    assert math.sqrt(e.sum()) == pytest.approx(spec.degradation.floor_rms_g, rel=0.05)


_PRONOSTIA = Path(os.environ.get(runs.ENV_DIR) or Path(__file__).resolve().parent.parent.parent / "shared" / "pronostia")


@pytest.mark.skipif(not (_PRONOSTIA / "Bearing1_1.npz").exists(),
                    reason=f"PRONOSTIA runs not found in {_PRONOSTIA} (set FAULTGEN_PRONOSTIA_DIR)")
def test_pronostia_life_law_is_the_fit_to_the_six_learning_lives():
    # configs/pronostia.toml's log-normal initiation: maximum likelihood on ln((life - 740 s) / L10) of the
    # six learning runs (740 s: the simulated spall propagation's median), rounded
    from generator.life import trajectory as tj

    conditions = {"1": (1800.0, 4000.0), "2": (1650.0, 4200.0), "3": (1500.0, 5000.0)}
    ln_x = []
    for run in runs.read_runs(_PRONOSTIA):
        speed, load = conditions[run.run_id[7]]
        ln_x.append(math.log((run.life_s - 740.0) / dg.l10_seconds(4000.0, load, speed)))
    deg = tj.load_spec(CONFIG).degradation
    assert len(ln_x) == 6
    assert deg.initiation_life_factor * float(dg.reliability_factor(0.5)) == pytest.approx(math.exp(np.mean(ln_x)),
                                                                                         rel=0.01)
    assert deg.initiation_log_sigma == pytest.approx(np.std(ln_x), abs=0.005)
