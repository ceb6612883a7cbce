"""Control laws (seed eqs. 20, 25, 37, 41, 42) and the configured controllers."""

import math

from davinci_control import laws
from davinci_control.controllers import (ComputedTorqueController, ControllerConfig,
                                         inertia_min, parse_config, PdController)
from davinci_dynamics import dynamics
from davinci_dynamics.model import load_model
import numpy as np
import pytest


@pytest.fixture(scope='module', params=['default', 'seed'])
def model(request):
    return load_model(request.param)


def test_pd_gains_hand_values():
    # w_n = 2 pi 50 = 314.159265...; kp = B w_n^2, kd = 2 B zeta w_n.
    kp, kd = laws.pd_gains([2.0, 0.5, 3.0], 50.0, 1.0)
    w = 2 * math.pi * 50
    assert np.allclose(kp, [2 * w * w, 0.5 * w * w, 3 * w * w], rtol=1e-15)
    assert np.allclose(kd, [4 * w, w, 6 * w], rtol=1e-15)
    assert kp[0] == pytest.approx(197392.0880217872, rel=1e-12)
    assert kd[0] == pytest.approx(1256.6370614359173, rel=1e-12)
    # per-joint frequency and damping; scalars broadcast
    kp, kd = laws.pd_gains(1.0, [40.0, 50.0, 100.0], [1.0, 0.5, 2.0])
    assert np.allclose(kp, (2 * math.pi * np.array([40.0, 50.0, 100.0])) ** 2)
    assert np.allclose(kd, 2 * np.array([1.0, 0.5, 2.0]) * 2 * math.pi
                       * np.array([40.0, 50.0, 100.0]))
    with pytest.raises(ValueError, match='b_max'):
        laws.pd_gains([1.0, -1.0, 1.0], 50.0, 1.0)
    with pytest.raises(ValueError, match='damping_ratio'):
        laws.pd_gains(1.0, 50.0, 0.0)


def test_pd_hand_values():
    q = np.array([0.1, -0.2, 0.05])
    qd = np.array([1.0, 2.0, -0.5])
    q_d = np.array([0.0, 0.1, 0.1])
    kp = np.array([100.0, 200.0, 300.0])
    kd = np.array([10.0, 20.0, 30.0])
    # -kd qd - kp (q - q_d) = (-10 - 10, -40 + 60, 15 + 15)
    assert np.allclose(laws.pd(q, qd, q_d, kp, kd), [-20.0, 20.0, 30.0], atol=1e-12)
    # with qd_d: -kd (qd - qd_d) - kp e
    qd_d = np.array([1.0, 1.0, 1.0])
    assert np.allclose(laws.pd(q, qd, q_d, kp, kd, qd_d=qd_d), [-10.0, 40.0, 60.0],
                       atol=1e-12)
    assert np.array_equal(laws.pd(q_d, np.zeros(3), q_d, kp, kd), np.zeros(3))


def test_computed_torque_gains_hand_values():
    kp, kd = laws.computed_torque_gains(50.0, 1.0)
    assert kp.shape == (1,) or kp.shape == ()
    assert float(np.ravel(kp)[0]) == pytest.approx(98696.04401089358, rel=1e-12)
    assert float(np.ravel(kd)[0]) == pytest.approx(628.3185307179587, rel=1e-12)
    kp, kd = laws.computed_torque_gains([40.0, 50.0, 100.0], 0.7)
    assert kp.shape == (3,)
    assert np.allclose(kd, 1.4 * 2 * math.pi * np.array([40.0, 50.0, 100.0]))


def _random_states(model, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(model.q_min), model.q_min, -1.0)
    hi = np.where(np.isfinite(model.q_max), model.q_max, 1.0)
    lo[2] = max(lo[2], 0.01)
    for _ in range(n):
        yield (rng.uniform(lo, hi), rng.normal(0, 1.0, 3), rng.uniform(lo, hi),
               rng.normal(0, 1.0, 3), rng.normal(0, 5.0, 3))


def test_computed_torque_exact_model_linearizes(model):
    kp, kd = laws.computed_torque_gains([40.0, 50.0, 100.0], 1.0)
    for q, qd, q_d, qd_d, qdd_d in _random_states(model, 50, seed=3):
        tau = laws.computed_torque(model, q, qd, q_d, qd_d, qdd_d, kp, kd)
        u = qdd_d - kd * (qd - qd_d) - kp * (q - q_d)
        qdd = dynamics.forward_dynamics(model, q, qd, tau)
        assert np.max(np.abs(qdd - u)) <= 1e-9 * max(1.0, np.max(np.abs(u)))
        # the one-pass form equals n^ + B^ u
        tau2, b_hat, n_hat = laws.computed_torque_split(model, q, qd, q_d, qd_d, qdd_d, kp, kd)
        assert np.allclose(tau, tau2, rtol=1e-12, atol=1e-9)
        assert np.allclose(tau2, n_hat + b_hat @ u, rtol=0, atol=0)


def test_computed_torque_with_scaled_estimate(model):
    # B^ = s B, n^ = s n  =>  tau = s (n + B u)  and the plant sees qdd = s u + (s - 1) B^-1 n.
    s = 0.8
    hat = model.scaled(s)
    kp, kd = laws.computed_torque_gains(50.0, 1.0)
    for q, qd, q_d, qd_d, qdd_d in _random_states(model, 20, seed=4):
        tau_hat = laws.computed_torque(hat, q, qd, q_d, qd_d, qdd_d, kp, kd)
        tau = laws.computed_torque(model, q, qd, q_d, qd_d, qdd_d, kp, kd)
        assert np.allclose(tau_hat, s * tau, rtol=1e-10, atol=1e-9)


def test_parse_config_defaults_and_validation():
    cfg = parse_config({})
    assert cfg == ControllerConfig()
    assert cfg.delay_steps == 0
    cfg = parse_config({'natural_frequency_hz': [40, 50, 60], 'damping_ratio': 0.9,
                        'mode': 'realtime', 'b_max': [], 'q3_nominal_m': None})
    assert cfg.natural_frequency_hz == (40.0, 50.0, 60.0)
    assert cfg.damping_ratio == (0.9, 0.9, 0.9)
    assert cfg.b_max is None and cfg.q3_nominal_m is None and cfg.delay_steps == 1
    assert parse_config({'b_max': [1, 2, 3]}).b_max == (1.0, 2.0, 3.0)
    for bad, key in (({'natural_frequency_hz': [1.0, 2.0]}, 'natural_frequency_hz'),
                     ({'damping_ratio': -1.0}, 'damping_ratio'),
                     ({'mode': 'fast'}, 'mode'),
                     ({'control_period_s': 0.0}, 'control_period_s'),
                     ({'control_period_s': 1.5e-10}, 'control_period_s'),
                     ({'mass_scale': 0.0}, 'mass_scale'),
                     ({'b_max': [1.0, 0.0, 1.0]}, 'b_max'),
                     ({'model': ''}, 'model')):
        with pytest.raises(ValueError, match=key):
            parse_config(bad)


def test_pd_controller_uses_worst_case_inertia(model):
    cfg = parse_config({'natural_frequency_hz': 50.0})
    ctl = PdController(model, cfg)
    wc = dynamics.worst_case_inertia(model)
    assert np.array_equal(ctl.b_max, wc.b_max)
    kp, kd = laws.pd_gains(wc.b_max, 50.0, 1.0)
    assert np.array_equal(ctl.kp, kp) and np.array_equal(ctl.kd, kd)
    q, qd, q_d = np.array([0.1, 0.2, 0.1]), np.array([0.3, -0.1, 0.02]), np.zeros(3)
    assert np.array_equal(ctl.compute(q, qd, q_d, np.ones(3), np.ones(3)),
                          laws.pd(q, qd, q_d, kp, kd))
    text = '\n'.join(ctl.summary_lines())
    assert 'B_max[yaw]' in text and 'phase margin' in text
    # the design loop at 50 Hz, 1 ms, lockstep: 58 deg everywhere
    assert np.allclose(ctl.design_phase_margins_deg(), 58.2, atol=0.1)
    # b_max override
    ctl2 = PdController(model, parse_config({'b_max': [1.0, 2.0, 3.0]}))
    assert np.array_equal(ctl2.b_max, [1.0, 2.0, 3.0])


def test_inertia_min_bounds_the_diagonal(model):
    b_min, where = inertia_min(model, grid=5)
    wc = dynamics.worst_case_inertia(model)
    assert np.all(b_min <= wc.b_max + 1e-12)
    for i in range(3):
        assert dynamics.mass_matrix(model, where[i])[i, i] == pytest.approx(b_min[i])
    # B_33 is the constant total mass moved by the insertion: m5
    assert b_min[2] == pytest.approx(model.links[4].mass, rel=1e-12)


def test_ct_controller_margins_and_compute(model):
    ctl = ComputedTorqueController(model, parse_config({'mass_scale': 0.9, 'mode': 'realtime'}))
    assert set(ctl.margins) == {'design', 'mass_scale 0.9'}
    assert np.allclose(ctl.design_phase_margins_deg(), 20.6, atol=0.1)
    assert ctl.margin_warnings()  # 20.6 deg < 30 deg
    q, qd = np.array([0.1, 0.2, 0.1]), np.array([0.3, -0.1, 0.02])
    q_d, qd_d, qdd_d = np.zeros(3), np.ones(3), np.ones(3)
    assert np.array_equal(ctl.compute(q, qd, q_d, qd_d, qdd_d),
                          laws.computed_torque(model.scaled(0.9), q, qd, q_d, qd_d, qdd_d,
                                               ctl.kp, ctl.kd))
