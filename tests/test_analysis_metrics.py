"""Metrics on synthetic signals with known answers."""

import math

from davinci_experiments.bag_io import RunData
from davinci_experiments.metrics import constant_tail_start, effort_limits, joint_metrics
from davinci_experiments.metrics import max_abs, plant_saturation, rms, run_metrics
from davinci_experiments.metrics import saturation_counts, step_metrics, step_segment
import numpy as np
import pytest


def second_order_step(t, zeta, wn):
    """Return the unit step response of wn² / (s² + 2 ζ wn s + wn²) at times t (s)."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    damped = np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t)
    return 1 - np.exp(-zeta * wn * t) * damped


def exact_settling_time(zeta, wn, band=0.02, horizon=4.0, dt=1e-6):
    """Return the 2 % settling time found on a 1 µs grid (independent of the metric)."""
    t = np.arange(0.0, horizon, dt)
    outside = np.flatnonzero(np.abs(second_order_step(t, zeta, wn) - 1.0) > band)
    return t[outside[-1] + 1]


ZETA, WN = 0.5, 2 * math.pi * 1.5


def test_second_order_step_overshoot_settling_and_steady_state():
    t = np.arange(0, 5000) * 1e-3
    y = second_order_step(t, ZETA, WN)
    m = step_metrics(t, y, np.ones_like(t))
    expected_os = 100 * math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA ** 2))  # 16.30 %
    assert m['overshoot_pct'] == pytest.approx(expected_os, abs=0.01)
    assert m['settling_time_s'] == pytest.approx(exact_settling_time(ZETA, WN), abs=2e-4)
    assert abs(m['steady_state_error']) < 1e-9
    assert m['step_time_s'] == 0.0 and m['step_amplitude'] == 1.0


def test_delayed_negative_step_with_offset():
    t = np.arange(0, 6000) * 1e-3
    t0 = 1.0
    after = t >= t0
    r = np.where(after, -0.5, 0.0)
    y = np.where(after, -0.5 * 0.98 * second_order_step(np.clip(t - t0, 0, None), ZETA, WN),
                 0.0)
    m = step_metrics(t, y, r)
    assert m['step_time_s'] == pytest.approx(t0)
    assert m['step_amplitude'] == pytest.approx(-0.5)
    peak = 0.98 * (1 + math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA ** 2)))
    assert m['overshoot_pct'] == pytest.approx(100 * (peak - 1), abs=0.01)
    assert m['steady_state_error'] == pytest.approx(-0.5 - (-0.5 * 0.98), rel=1e-6)


def test_smooth_or_short_references_are_not_step_like():
    t = np.arange(0, 3000) * 1e-3
    assert step_segment(t, np.sin(t), np.sin(t)) is None           # never constant
    r = np.minimum(t, 1.0)                                          # smooth ramp then hold
    assert step_segment(t, r - 1e-3, r) is None
    stairs = np.where(t >= 1.0, 0.5, 0.0) + np.where(t >= 2.0, 0.5, 0.0)  # last of 2 steps
    assert step_segment(t, np.where(t >= 2.0, 0.5, stairs), stairs) == (2000, 0.5)
    r = np.where(t > 2.9, 1.0, 0.0)                                 # tail of 3 %: too short
    assert step_segment(t, np.zeros_like(t), r) is None
    assert step_metrics(t, np.ones_like(t), np.ones_like(t)) is None  # no amplitude
    assert constant_tail_start(np.where(t >= 1.5, 2.0, 0.0)) == 1500


def test_not_settled_at_the_end_gives_none():
    t = np.arange(0, 2000) * 1e-3
    y = 1 - np.exp(-0.5 * t)   # slow first order, still 37 % away at the end
    m = step_metrics(t, y, np.ones_like(t))
    assert m['settling_time_s'] is None
    assert m['overshoot_pct'] == 0.0


def test_rms_max_and_joint_metrics_of_known_errors():
    t = np.arange(0, 10000) * 1e-3
    a = 0.01
    q_d = np.stack([np.sin(t), np.cos(t), 0.1 + 0 * t], axis=1)
    q = q_d - a * np.sin(2 * math.pi * t)[:, None]          # whole periods: RMS = a/√2
    qd_d = np.zeros_like(q)
    qd = np.full_like(q, 0.2)
    effort = np.stack([3 * np.sin(t), -4 * np.ones_like(t), np.zeros_like(t)], axis=1)
    m = joint_metrics(t, q, qd, q_d, qd_d, effort)
    assert len(m) == 3
    for j in range(3):
        assert m[j]['rms_position_error'] == pytest.approx(a / math.sqrt(2), rel=1e-3)
        assert m[j]['max_position_error'] == pytest.approx(a, rel=1e-6)
        assert m[j]['rms_velocity_error'] == pytest.approx(0.2)
        assert m[j]['max_velocity_error'] == pytest.approx(0.2)
    assert m[0]['peak_effort'] == pytest.approx(3.0, rel=1e-6)
    assert m[1]['rms_effort'] == pytest.approx(4.0)
    # a constant reference that the joint starts on is no step
    assert [mj['step_like'] for mj in m] == [False, False, False]
    assert m[0]['overshoot_pct'] is None
    assert rms([]) is None and max_abs([np.nan]) is None


def test_saturation_counts_and_limits():
    effort = np.array([[1.0, -2.0, 0.0], [0.5, 2.0, 3.0], [-1.0, 1.0, 3.0]])
    assert saturation_counts(effort, [1.0, 2.0, np.inf]) == [2, 2, 0]
    assert effort_limits({'plant': {'tau_max': [1, 2, 3]}}, 3).tolist() == [1.0, 2.0, 3.0]
    assert effort_limits({'tau_max': [1, 2]}, 3) is None
    assert effort_limits({}, 3) is None
    diags = {'controller': {'hardware_id': '', 'values': {'saturation_count': '99'}},
             'plant_node: state': {'hardware_id': 'plant', 'values': {'saturation_count': '7'}}}
    assert plant_saturation(diags, 3) == (7, None)
    diags = {'x': {'hardware_id': 'plant', 'values': {'saturation_count': '[1, 2, 3]'}}}
    assert plant_saturation(diags, 3) == (6, [1, 2, 3])
    assert plant_saturation({}, 3) is None


def _run(**extra):
    t = np.arange(0, 3000) * 1e-3
    y = second_order_step(t, ZETA, WN)
    q = np.stack([y, 0.5 * y, 0.1 + 0.01 * y], axis=1)
    q_d = np.stack([np.ones_like(t), 0.5 * np.ones_like(t), 0.11 * np.ones_like(t)], axis=1)
    effort = np.clip(50 * (q_d - q), -20, 20)
    fields = {'name': 'r', 'bag': 'b', 'joint_names': ('yaw', 'pitch', 'insertion'), 't': t,
              'q': q, 'qd': np.gradient(q, t, axis=0), 'effort': effort, 'q_d': q_d,
              'qd_d': np.zeros_like(q), 'qdd_d': np.zeros_like(q)}
    fields.update(extra)
    return RunData(**fields)


def test_run_metrics_tip_error_and_saturation_sources():
    run = _run()
    run.t_tip = run.t
    run.p_tip = np.zeros((run.t.size, 3))
    run.p_ref = np.tile([0.003, 0.004, 0.0], (run.t.size, 1))   # 5 mm everywhere
    res = run_metrics(run)
    assert res['tip_error']['rms'] == pytest.approx(0.005)
    assert res['tip_error']['max'] == pytest.approx(0.005)
    expected_os = 100 * math.exp(-ZETA * math.pi / math.sqrt(1 - ZETA ** 2))
    for joint in ('yaw', 'pitch', 'insertion'):
        assert res['joints'][joint]['overshoot_pct'] == pytest.approx(expected_os, abs=0.01)
    assert res['saturation'] == {'source': 'unavailable', 'total': None, 'per_joint': None}

    run = _run(config={'tau_max': [20.0, 20.0, 20.0]})
    res = run_metrics(run)
    expected = int(np.sum(np.abs(run.effort) >= 20.0))
    assert expected > 0
    assert res['saturation']['source'] == 'effort_limits'
    assert res['saturation']['total'] == expected
    assert res['tip_error'] is None

    run = _run(config={'tau_max': [20.0, 20.0, 20.0]},
               diagnostics={'plant': {'hardware_id': 'plant', 'level': 0, 'message': '',
                                      'values': {'saturation_count': '12'}}})
    assert run_metrics(run)['saturation'] == {'source': 'diagnostics', 'total': 12,
                                              'per_joint': None}
