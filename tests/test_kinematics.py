"""Kinematics: the facts of design §3, FK/IK, Jacobians against finite differences."""

import numpy as np
import pytest

from davinci_dynamics import kinematics as kin
from davinci_dynamics.model import load_model


@pytest.fixture(scope='module', params=['default', 'seed'])
def model(request):
    return load_model(request.param)


def samples(n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield np.array([rng.uniform(-1.5, 1.5), rng.uniform(-0.9, 0.9), rng.uniform(0.02, 0.24)])


def test_tip_closed_form_and_rcm(model):
    for q in samples(200):
        expected = q[2] * np.array([-np.cos(q[0]) * np.cos(q[1]),
                                    -np.sin(q[0]) * np.cos(q[1]), np.sin(q[1])])
        assert np.allclose(kin.tip_position(model, q), expected, atol=1e-14)
        # remote centre of motion: the instrument axis z5 passes through the base origin
        p, R = kin.tip_pose(model, q)
        axis = R[:, 2]
        assert np.linalg.norm(np.cross(axis, p)) < 1e-13


def test_link3_only_translates(model):
    q_a = np.array([0.3, -0.4, 0.1])
    q_b = np.array([0.3, 0.6, 0.2])
    Ra = kin.frames(model, q_a)[0][2]
    Rb = kin.frames(model, q_b)[0][2]
    assert np.allclose(Ra, Rb, atol=1e-14)


def test_tip_independent_of_sigma(model):
    from dataclasses import replace
    other = replace(model, sigma=0.7)
    for q in samples(20):
        assert np.allclose(kin.tip_position(model, q), kin.tip_position(other, q), atol=1e-14)


def test_fk_ik_identity(model):
    for q in samples(200, seed=1):
        q_back = kin.inverse_kinematics(model, kin.tip_position(model, q))
        assert np.allclose(q_back, q, atol=1e-12)


def test_ik_rejects_unreachable():
    model = load_model('default')
    with pytest.raises(kin.UnreachableError, match='remote centre'):
        kin.inverse_kinematics(model, [0.0, 0.0, 0.0])
    with pytest.raises(kin.UnreachableError, match='yaw axis'):
        kin.inverse_kinematics(model, [0.0, 0.0, 0.1])
    with pytest.raises(kin.UnreachableError, match='insertion'):
        kin.inverse_kinematics(model, [-0.5, 0.0, 0.0])   # insertion 0.5 > 0.24
    with pytest.raises(kin.UnreachableError, match='pitch'):
        kin.inverse_kinematics(model, [-0.05, 0.0, 0.15])  # pitch 1.25 > 0.93


def test_ik_branch_continuity():
    model = load_model('seed')
    # atan2 alone jumps from +pi to -pi as y crosses 0 behind the arm; q_near keeps it
    q = kin.inverse_kinematics(model, [1.0, -0.01, 0.2], q_near=[3.1, 0, 0])
    assert q[0] == pytest.approx(np.pi - np.arctan(0.01), abs=1e-9)
    q = kin.inverse_kinematics(model, [1.0, 0.01, 0.2], q_near=[3.1, 0, 0])
    assert q[0] == pytest.approx(np.pi + np.arctan(0.01), abs=1e-9)
    q = kin.inverse_kinematics(model, [1.0, 0.01, 0.2])
    assert q[0] == pytest.approx(-np.pi + np.arctan(0.01), abs=1e-9)


def test_jacobian_vs_central_differences(model):
    h = 1e-6
    for q in samples(100, seed=2):
        J = kin.tip_jacobian(model, q)
        Jn = np.column_stack([(kin.tip_position(model, q + h * e)
                               - kin.tip_position(model, q - h * e)) / (2 * h)
                              for e in np.eye(3)])
        assert np.allclose(J, Jn, atol=1e-8)
        assert abs(np.linalg.det(J)) == pytest.approx(q[2] ** 2 * abs(np.cos(q[1])), rel=1e-12)


def test_jacobian_dot_qd_vs_differences(model):
    rng = np.random.default_rng(3)
    h = 1e-6
    for q in samples(100, seed=3):
        qd = rng.normal(0, 1, 3)
        Jd = (kin.tip_jacobian(model, q + h * qd) - kin.tip_jacobian(model, q - h * qd)) / (2 * h)
        assert np.allclose(kin.tip_jacobian_dot_qd(model, q, qd), Jd @ qd, atol=1e-7)


def test_singularity_margins_and_check(model):
    assert kin.singularity_margins(model, [0, 0, 0.1]) == pytest.approx((0.1, 1.0))
    problems = kin.check_configuration(model, np.array([0.0, 0.0, 0.001]), min_insertion_m=0.01)
    assert any('remote-centre' in p for p in problems)
    problems = kin.check_configuration(model, np.array([0.0, 1.5, 0.1]), min_cos_pitch=0.2)
    assert any('yaw-axis' in p for p in problems)
