"""Margins of the sampled PD loop: limits, known figures, independent cross-checks."""

import math

from davinci_control import stability as st
import numpy as np
import pytest


def test_continuous_reference_values():
    assert st.continuous_phase_margin_deg(1.0) == pytest.approx(76.345, abs=1e-3)
    assert st.continuous_crossover_ratio(1.0) == pytest.approx(math.sqrt(2 + math.sqrt(5)))


@pytest.mark.parametrize('zeta', [0.7, 1.0, 2.0])
def test_small_period_tends_to_continuous_margin(zeta):
    f_n = 50.0
    m = st.design_margins(f_n, zeta, 1e-7, 0)
    assert m.stable
    assert m.phase_margin_deg == pytest.approx(st.continuous_phase_margin_deg(zeta), abs=0.01)
    assert m.crossover_rad_s / (2 * math.pi * f_n) == pytest.approx(
        st.continuous_crossover_ratio(zeta), rel=1e-4)
    # the sampled loop loses w_c T / 2 (ZOH) plus w_c T d (delay) of phase, to first order
    prev = None
    for T in (1e-4, 1e-5, 1e-6):
        pm = st.design_margins(f_n, zeta, T, 1).phase_margin_deg
        lag = math.degrees(1.5 * m.crossover_rad_s * T)
        assert pm == pytest.approx(st.continuous_phase_margin_deg(zeta) - lag, abs=0.02)
        if prev is not None:
            assert pm > prev
        prev = pm


def test_figures_at_one_millisecond():
    figures = {(f, d): st.design_margins(f, 1.0, 1e-3, d) for f in (40, 50, 100)
               for d in (0, 1)}
    pm = {k: m.phase_margin_deg for k, m in figures.items()}
    assert pm[(40, 0)] == pytest.approx(61.8, abs=0.1)
    assert pm[(40, 1)] == pytest.approx(31.9, abs=0.1)
    assert pm[(50, 0)] == pytest.approx(58.2, abs=0.1)
    assert pm[(50, 1)] == pytest.approx(20.6, abs=0.1)
    assert pm[(100, 0)] == pytest.approx(39.6, abs=0.1)
    for k in ((40, 0), (40, 1), (50, 0), (50, 1), (100, 0)):
        assert figures[k].stable
    # 100 Hz with one step of delay: the loop is unstable
    bad = figures[(100, 1)]
    assert not bad.stable and bad.pole_radius > 1.0 and bad.phase_margin_deg < 0.0
    assert 'UNSTABLE' in st.margin_warning(bad)
    assert st.margin_warning(figures[(40, 0)]) is None
    assert 'below 30 deg' in st.margin_warning(figures[(50, 1)])
    assert st.margin_warning(figures[(50, 1)], min_phase_margin_deg=20.0) is None


def test_loop_transfer_matches_state_space():
    kp, kd, B, T = 3.0e4, 2.0e2, 0.7, 1e-3
    A = np.array([[1.0, T], [0.0, 1.0]])
    gamma = np.array([T * T / (2 * B), T / B])
    K = np.array([kp, kd])
    for d in (0, 1, 2):
        for theta in (0.01, 0.3, 1.0, 2.5):
            z = np.exp(1j * theta)
            ref = K @ np.linalg.solve(z * np.eye(2) - A, gamma) * z ** (-d)
            assert st.loop_transfer(z, kp, kd, B, T, d) == pytest.approx(ref, rel=1e-12)


@pytest.mark.parametrize('d', [0, 1, 2])
def test_pole_radius_matches_simulation(d):
    # simulate the sampled loop with the delay line; the state decays like radius^k
    kp, kd, B, T = (2 * math.pi * 50) ** 2, 2 * 2 * math.pi * 50, 1.0, 1e-3
    radius = st.loop_margins(kp, kd, B, T, d).pole_radius
    x = np.array([1.0, 0.0])
    hist = [x.copy()] * (d + 1)
    norms = []
    for _ in range(400):
        u = -(kp * hist[0][0] + kd * hist[0][1])
        x = np.array([x[0] + T * x[1] + T * T / (2 * B) * u, x[1] + T / B * u])
        hist = hist[1:] + [x.copy()]
        norms.append(np.linalg.norm(x))
    rate = (norms[-1] / norms[-101]) ** (1 / 100)
    assert rate == pytest.approx(radius, rel=2e-2)


@pytest.mark.parametrize('f_n,d', [(40, 0), (50, 1), (100, 0)])
def test_gain_margin_puts_a_pole_on_the_unit_circle(f_n, d):
    m = st.design_margins(f_n, 1.0, 1e-3, d)
    assert math.isfinite(m.gain_margin) and m.gain_margin > 1.0
    w = 2 * math.pi * f_n
    at = st.loop_margins(m.gain_margin * w * w, m.gain_margin * 2 * w, 1.0, 1e-3, d)
    assert at.pole_radius == pytest.approx(1.0, abs=1e-6)
    below = st.loop_margins(0.99 * m.gain_margin * w * w, 0.99 * m.gain_margin * 2 * w, 1.0,
                            1e-3, d)
    assert below.stable


def test_phase_margin_is_the_delay_that_destabilizes():
    # a loop with PM phi at w_c tolerates an extra pure delay of phi / w_c: check with whole
    # steps at a setting where the margin is a few steps' worth of phase
    T = 1e-4
    m = st.design_margins(50, 1.0, T, 0)
    steps = math.radians(m.phase_margin_deg) / (m.crossover_rad_s * T)
    assert st.design_margins(50, 1.0, T, int(math.floor(steps))).stable
    assert not st.design_margins(50, 1.0, T, int(math.ceil(steps))).stable


def test_gain_ratio_models_inertia_below_design():
    # PD designed on B_max, run on B = B_max / 2: same as gain_ratio 2, and stiffer
    w = 2 * math.pi * 50
    a = st.loop_margins(2.0 * w * w, 2.0 * 2 * w, 1.0, 1e-3, 0)
    b = st.design_margins(50, 1.0, 1e-3, 0, gain_ratio=2.0)
    assert a == b
    assert a.stable and a.phase_margin_deg < st.design_margins(50, 1.0, 1e-3, 0).phase_margin_deg
    c = st.loop_margins(w * w, 2 * w, 0.5, 1e-3, 0)
    assert c.phase_margin_deg == pytest.approx(a.phase_margin_deg, abs=1e-9)
    assert c.pole_radius == pytest.approx(a.pole_radius, rel=1e-9)
    # ten times below design at 50 Hz and 1 ms (the default model's yaw): unstable
    assert not st.design_margins(50, 1.0, 1e-3, 0, gain_ratio=10.0).stable


def test_input_validation():
    with pytest.raises(ValueError, match='period_s'):
        st.loop_margins(1.0, 1.0, 1.0, 0.0)
    with pytest.raises(ValueError, match='delay_steps'):
        st.loop_margins(1.0, 1.0, 1.0, 1e-3, -1)
    with pytest.raises(ValueError, match='kd'):
        st.loop_margins(1.0, math.nan, 1.0, 1e-3)
