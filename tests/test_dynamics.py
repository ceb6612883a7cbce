"""Newton-Euler dynamics against Pinocchio, against itself, and against physics."""

import numpy as np
import pinocchio as pin
import pytest

from davinci_dynamics import dynamics as dyn
from davinci_dynamics.model import load_model
from davinci_dynamics.plant import Plant, PlantConfig
import pinocchio_reference

N_STATES = 120


def random_states(model, n, seed=0):
    """Yield n random (q, qd, qdd) inside the (finite part of the) joint-limit box."""
    rng = np.random.default_rng(seed)
    lo = np.where(np.isfinite(model.q_min), model.q_min, -1.0)
    hi = np.where(np.isfinite(model.q_max), model.q_max, 1.0)
    lo[2] = max(lo[2], 0.01)
    for _ in range(n):
        yield rng.uniform(lo, hi), rng.normal(0, 2.0, 3), rng.normal(0, 5.0, 3)


def rel_err(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


@pytest.fixture(scope='module', params=['default', 'seed'])
def model(request):
    return load_model(request.param)


@pytest.fixture(scope='module')
def reference(model):
    pm, G = pinocchio_reference.build(model)
    return pm, pm.createData(), G


def test_against_pinocchio(model, reference):
    pm, data, G = reference
    for q, qd, qdd in random_states(model, N_STATES):
        q5, v5, a5 = G @ q, G @ qd, G @ qdd
        assert rel_err(dyn.inverse_dynamics(model, q, qd, qdd),
                       G.T @ pin.rnea(pm, data, q5, v5, a5)) < 1e-9
        M5 = pin.crba(pm, data, q5)
        M5 = np.triu(M5) + np.triu(M5, 1).T
        assert rel_err(dyn.mass_matrix(model, q), G.T @ M5 @ G) < 1e-9
        g_ref = G.T @ pin.computeGeneralizedGravity(pm, data, q5)
        assert rel_err(dyn.gravity_torques(model, q), g_ref) < 1e-9
        n_ref = G.T @ pin.nonLinearEffects(pm, data, q5, v5)
        assert rel_err(dyn.nonlinear_torques(model, q, qd), n_ref) < 1e-9
        assert rel_err(dyn.velocity_torques(model, q, qd), n_ref - g_ref) < 1e-9


def test_internal_consistency(model):
    for q, qd, qdd in random_states(model, N_STATES, seed=1):
        B = dyn.mass_matrix(model, q)
        assert np.allclose(B, B.T, rtol=0, atol=1e-14)
        assert np.linalg.eigvalsh(B)[0] > 0
        tau = dyn.inverse_dynamics(model, q, qd, qdd)
        split = B @ qdd + dyn.velocity_torques(model, q, qd) + dyn.gravity_torques(model, q)
        assert rel_err(tau, split) < 1e-12
        assert rel_err(dyn.forward_dynamics(model, q, qd, tau), qdd) < 1e-10
        assert B[2, 2] == pytest.approx(model.links[4].mass, abs=1e-14)


def test_b33_is_m5_exactly():
    model = load_model('seed')
    for q, _, _ in random_states(model, 20, seed=5):
        assert dyn.mass_matrix(model, q)[2, 2] == pytest.approx(3.0, abs=1e-14)


def test_power_balance(model):
    """d/dt (kinetic energy) = qd^T (tau - g): B_dot - 2C is skew-symmetric."""
    h = 1e-6
    for q, qd, qdd in random_states(model, 30, seed=2):
        tau = dyn.inverse_dynamics(model, q, qd, qdd)
        ke = dyn.kinetic_energy
        d_ke = (ke(model, q + h * qd, qd + h * qdd) - ke(model, q - h * qd, qd - h * qdd)) / (2 * h)
        power = qd @ (tau - dyn.gravity_torques(model, q))
        assert d_ke == pytest.approx(power, rel=1e-6, abs=1e-8)


def test_potential_energy_gradient_is_gravity(model):
    h = 1e-6
    for q, _, _ in random_states(model, 20, seed=3):
        grad = [(dyn.potential_energy(model, q + h * e) - dyn.potential_energy(model, q - h * e))
                / (2 * h) for e in np.eye(3)]
        assert np.allclose(grad, dyn.gravity_torques(model, q), rtol=1e-6, atol=1e-8)


def test_energy_conserved_without_torque_gravity_friction():
    model = load_model('seed').with_gravity([0.0, 0.0, 0.0])
    cfg = PlantConfig(control_period_s=0.001, substeps=4, q0=(0.2, -0.3, 0.3),
                      qd0=(1.5, -0.8, 0.2), hard_stops=False, saturate=False)
    plant = Plant(model, cfg)
    e0 = plant.energy()
    for _ in range(2000):   # 2 s
        plant.step(np.zeros(3))
    assert abs(plant.energy() - e0) / e0 < 1e-8
    assert np.linalg.norm(plant.q - np.array(cfg.q0)) > 0.5   # it really moved


def test_worst_case_inertia():
    seed = load_model('seed')
    wc = dyn.worst_case_inertia(seed)
    assert wc.q3_nominal == 0.5
    assert wc.b_max[2] == pytest.approx(3.0, abs=1e-12)
    rng = np.random.default_rng(4)
    for _ in range(300):   # no sampled configuration beats the reported maxima
        q = np.array([rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi / 2, np.pi / 2), 0.5])
        assert np.all(np.diag(dyn.mass_matrix(seed, q)) <= wc.b_max + 1e-9)
    for j in range(3):
        assert dyn.mass_matrix(seed, wc.q_argmax[j])[j, j] == pytest.approx(wc.b_max[j])
    default = load_model('default')
    wcd = dyn.worst_case_inertia(default)
    assert np.all(wcd.q_argmax >= default.q_min - 1e-12)
    assert np.all(wcd.q_argmax <= default.q_max + 1e-12)
    for _ in range(300):
        q = rng.uniform(default.q_min, default.q_max)
        assert np.all(np.diag(dyn.mass_matrix(default, q)) <= wcd.b_max + 1e-9)
