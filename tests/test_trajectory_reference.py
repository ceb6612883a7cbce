"""Joint references: IK, Jacobian velocities, accelerations, determinism and configuration."""

import math

from davinci_dynamics import kinematics
from davinci_dynamics.model import load_model
from davinci_trajectory.path import vee
from davinci_trajectory.reference import (build_reference, ConfigError, load_path_file,
                                          ReferenceConfig, StepReference, SutureReference)
import numpy as np
import pytest

CASES = [('default', 'default', 'cubic'), ('default', 'default', 'rest_at_corners'),
         ('seed', 'seed', 'cubic'), ('seed', 'seed', 'rest_at_corners')]


@pytest.fixture(scope='module')
def models():
    return {name: load_model(name) for name in ('default', 'seed')}


@pytest.fixture(scope='module')
def references(models):
    out = {}
    for model_name, preset, law in CASES:
        config = ReferenceConfig(path_preset=preset, time_law=law)
        out[(model_name, preset, law)] = build_reference(models[model_name], config)
    return out


def away_from_corners(reference, times, margin=0.02):
    """Return the times whose s is not within a margin (fraction of t_f) of a junction."""
    junction_times = [reference.time_of(s) for s in reference.path.junctions]
    return [t for t in times
            if min(abs(t - tj) for tj in junction_times) > margin * reference.duration]


@pytest.mark.parametrize('case', CASES)
def test_forward_kinematics_and_jacobian_match_the_path(references, models, case):
    ref = references[case]
    model = models[case[0]]
    scale = max(ref.path.L, ref.path.rho)
    for t in np.linspace(0.0, ref.duration, 57):
        q, qd, qdd = ref.sample(t)
        p_d, R_d = ref.pose(t)
        np.testing.assert_allclose(kinematics.tip_position(model, q), p_d, atol=1e-12 * scale)
        p_dot, omega = ref.twist(t)
        np.testing.assert_allclose(kinematics.tip_jacobian(model, q) @ qd, p_dot,
                                   atol=1e-12 * scale)
        # Tip acceleration: J qdd + J_dot qd = R_alpha (r'' s_dot^2 + r' s_ddot).
        s, sd, sdd = ref.path_state(t)
        _, dp, ddp = ref.placed.derivatives(s)
        p_ddot = (kinematics.tip_jacobian(model, q) @ qdd
                  + kinematics.tip_jacobian_dot_qd(model, q, qd))
        np.testing.assert_allclose(p_ddot, ddp * sd**2 + dp * sdd,
                                   atol=1e-11 * scale * max(1.0, np.max(np.abs(qdd))))
        np.testing.assert_allclose(R_d @ R_d.T, np.eye(3), atol=1e-12)


@pytest.mark.parametrize('case', CASES)
def test_velocities_and_accelerations_match_finite_differences(references, case):
    ref = references[case]
    h = 1e-6 * ref.duration
    times = away_from_corners(ref, np.linspace(0.01, 0.99, 61) * ref.duration)
    assert len(times) > 30
    for t in times:
        q, qd, qdd = ref.sample(t)
        q_lo, qd_lo, _ = ref.sample(t - h)
        q_hi, qd_hi, _ = ref.sample(t + h)
        scale_v = max(1.0, float(np.max(np.abs(qd))))
        scale_a = max(1.0, float(np.max(np.abs(qdd))))
        np.testing.assert_allclose((q_hi - q_lo) / (2 * h), qd, atol=1e-6 * scale_v)
        np.testing.assert_allclose((qd_hi - qd_lo) / (2 * h), qdd, atol=1e-5 * scale_a)
        # Angular velocity omega_d = vect(R_dot R^T) (seed eq. 56).
        R_lo, R_hi = ref.pose(t - h)[1], ref.pose(t + h)[1]
        R = ref.pose(t)[1]
        omega_fd = vee((R_hi - R_lo) / (2 * h) @ R.T)
        np.testing.assert_allclose(ref.twist(t)[1], omega_fd,
                                   atol=1e-6 * max(1.0, np.linalg.norm(omega_fd)))


def test_rest_at_corners_reference_is_at_rest_at_corners(references):
    ref = references[('default', 'default', 'rest_at_corners')]
    for t_c in ref.time_law.rest_times:
        _, qd, _ = ref.sample(t_c)
        np.testing.assert_allclose(qd, 0.0, atol=1e-15)


def test_yaw_is_continuous_along_the_seed_path(references):
    """The seed's suture starts at yaw = -pi; no 2 pi jump anywhere along it."""
    ref = references[('seed', 'seed', 'cubic')]
    q1 = np.array([ref.sample(t)[0][0] for t in np.linspace(0.0, ref.duration, 4001)])
    assert q1[0] == pytest.approx(-math.pi)
    assert np.max(np.abs(np.diff(q1))) < 0.05
    assert np.all((q1 >= -2 * math.pi) & (q1 <= 2 * math.pi))


def test_sample_is_a_pure_function_of_t(models, references):
    ref = references[('seed', 'seed', 'cubic')]
    times = [7.25, 0.0, 3.3, 7.25, 1e-3, 10.0, 3.3]
    first = {}
    for t in times:
        out = b''.join(a.tobytes() for a in ref.sample(t))
        assert first.setdefault(t, out) == out
    fresh = build_reference(models['seed'], ReferenceConfig(path_preset='seed'))
    for t in times:
        assert b''.join(a.tobytes() for a in fresh.sample(t)) == first[t]
    # Held at rest at the end.
    q_end, qd_end, qdd_end = ref.sample(ref.duration + 5.0)
    np.testing.assert_array_equal(q_end, ref.sample(ref.duration)[0])
    np.testing.assert_array_equal(qd_end, 0.0)
    np.testing.assert_array_equal(qdd_end, 0.0)


def test_default_preset_geometry(models):
    geometry = load_path_file('default')
    assert geometry['L'] == 0.01 and geometry['rho'] == 0.008
    ref = build_reference(models['default'], ReferenceConfig())
    assert isinstance(ref, SutureReference)
    assert ref.duration == 10.0 and len(ref.corners) == 5
    # Starts at rest at p_alpha + R_alpha (0, 0, rho).
    p0, _ = ref.pose(0.0)
    np.testing.assert_allclose(p0, np.array(geometry['p_alpha'])
                               + np.array(geometry['R_alpha']) @ [0, 0, 0.008])
    seed = load_path_file('seed')
    assert seed['L'] == 2.0 and seed['rho'] == pytest.approx(math.pi)
    np.testing.assert_array_equal(seed['p_alpha'], [-0.15, 0.0, 0.0])
    np.testing.assert_array_equal(seed['R_alpha'], [[0, 0, 1], [1, 0, 0], [0, 1, 0]])


def test_step_reference(models):
    model = models['seed']
    ref = build_reference(model, {'kind': 'step', 'step_target': [1.0, 1.0, 1.0], 't_f': 2.0})
    assert isinstance(ref, StepReference) and ref.duration == 2.0
    for t in (0.0, 0.5, 2.0, 9.0):
        q, qd, qdd = ref.sample(t)
        np.testing.assert_array_equal(q, [1.0, 1.0, 1.0])
        np.testing.assert_array_equal(qd, 0.0)
        np.testing.assert_array_equal(qdd, 0.0)
    p, R = ref.pose(0.3)
    np.testing.assert_allclose(p, kinematics.tip_position(model, [1.0, 1.0, 1.0]))
    zero = build_reference(model, ReferenceConfig(kind='step', step_target=(0.0, 0.0, 0.0)))
    np.testing.assert_array_equal(zero.sample(1.0)[0], 0.0)     # seed §4.1


def test_config_errors_name_the_key(models, tmp_path):
    with pytest.raises(ConfigError, match='bogus'):
        ReferenceConfig.from_dict({'bogus': 1})
    with pytest.raises(ConfigError, match='t_f'):
        ReferenceConfig.from_dict({'t_f': -1.0})
    with pytest.raises(ConfigError, match='time_law'):
        ReferenceConfig.from_dict({'time_law': 'quintic'})
    with pytest.raises(ConfigError, match='step_target'):
        ReferenceConfig.from_dict({'step_target': [1.0, 2.0]})
    with pytest.raises(ConfigError, match='R_alpha'):
        ReferenceConfig.from_dict({'R_alpha': [[1, 0], [0, 1]]})
    with pytest.raises(ConfigError, match='path_preset'):
        ReferenceConfig.from_dict({'path_preset': 'nowhere'})
    with pytest.raises(ConfigError, match='kind'):
        ReferenceConfig.from_dict({'kind': 'circle'})
    bad = tmp_path / 'bad.yaml'
    bad.write_text('L: 0.01\nrho: 0.008\nR_alpha: [[1, 0, 0], [0, 1, 0], [0, 0, 1]]\n')
    with pytest.raises(ConfigError, match='p_alpha: missing key'):
        build_reference(models['default'], ReferenceConfig(path_file=str(bad)))
    improper = tmp_path / 'improper.yaml'
    improper.write_text('L: 0.01\nrho: 0.008\nR_alpha: [[1, 0, 0], [0, 1, 0], [0, 0, -1]]\n'
                        'p_alpha: [-0.14, 0, 0]\n')
    with pytest.raises(ConfigError, match='R_alpha must be a rotation'):
        build_reference(models['default'], ReferenceConfig(path_file=str(improper)))
    # Overrides of the preset's numbers.
    ref = build_reference(models['default'], ReferenceConfig(L=0.02, rho=0.005))
    assert ref.path.L == 0.02 and ref.path.rho == 0.005
