"""Degradation laws against their closed forms: ISO 281 L10 and a1, Paris-type spall growth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from generator.errors import ConfigError
from generator.life import degradation as dg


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
