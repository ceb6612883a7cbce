"""
Control laws of the seed's §3 and §4: decentralized PD and computed torque.

Pure, stateless functions on numpy arrays (no ROS imports).  Joint order and units follow the
model: q = (yaw rad, pitch rad, insertion m), qd in rad/s and m/s, tau in N m and N.
Gains are per joint (3,); a scalar broadcasts to every joint.

Decentralized PD (seed eqs. 20 and 25), designed on the worst-case inertia B_max:
    tau = -K_d qd - K_p (q - q_d),  K_p = B_max w_n^2,  K_d = 2 B_max zeta w_n.

Computed torque (seed eqs. 33, 37, 41 and 42), with an estimate (B^, n^) of the model:
    tau = n^(q, qd) + B^(q) (qdd_d - K_d e_dot - K_p e),  e = q - q_d,
    K_p = w_n^2,  K_d = 2 zeta w_n.
"""

import math

from davinci_dynamics import dynamics
import numpy as np


def natural_frequency_rad_s(natural_frequency_hz):
    """Return w_n = 2 pi f_n in rad/s for f_n in Hz (scalar or (3,))."""
    return 2.0 * math.pi * np.asarray(natural_frequency_hz, dtype=float)


def pd_gains(b_max, natural_frequency_hz, damping_ratio):
    """
    Return (kp (n,), kd (n,)) of the decentralized PD, seed eq. 25.

    b_max: worst-case inertia diag(B_max) (n,) in kg m^2 (revolute) or kg (prismatic).
    natural_frequency_hz: f_n, scalar or (n,), in Hz (w_n = 2 pi f_n).
    damping_ratio: zeta, scalar or (n,), dimensionless.
    kp is in N m/rad (N/m), kd in N m s/rad (N s/m).
    """
    b_max = np.asarray(b_max, dtype=float)
    w_n = natural_frequency_rad_s(natural_frequency_hz)
    zeta = np.asarray(damping_ratio, dtype=float)
    _check_positive(b_max, 'b_max')
    _check_positive(w_n, 'natural_frequency_hz')
    _check_positive(zeta, 'damping_ratio')
    kp = b_max * w_n ** 2
    kd = 2.0 * b_max * zeta * w_n
    shape = np.broadcast_shapes(b_max.shape, w_n.shape, zeta.shape)
    return np.broadcast_to(kp, shape).copy(), np.broadcast_to(kd, shape).copy()


def pd(q, qd, q_d, kp, kd, qd_d=None):
    """
    Return the decentralized PD torque tau (n,), seed eq. 20.

    q, qd: joint position (n,) [rad, m] and velocity (n,) [rad/s, m/s].
    q_d: desired position (n,).  kp, kd: gains (n,) or scalar.
    qd_d: desired velocity (n,); None (the seed's form) damps the absolute velocity,
    tau = -kd qd - kp (q - q_d); given, tau = -kd (qd - qd_d) - kp (q - q_d).
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    e = q - np.asarray(q_d, dtype=float)
    e_dot = qd if qd_d is None else qd - np.asarray(qd_d, dtype=float)
    return -np.asarray(kd, dtype=float) * e_dot - np.asarray(kp, dtype=float) * e


def computed_torque_gains(natural_frequency_hz, damping_ratio):
    """
    Return (kp, kd) of the computed-torque outer loop, seed eq. 41.

    natural_frequency_hz: f_n, scalar or (n,), in Hz; damping_ratio: zeta, scalar or (n,).
    kp = w_n^2 in 1/s^2 and kd = 2 zeta w_n in 1/s (gains on a unit inertia).
    """
    w_n = natural_frequency_rad_s(natural_frequency_hz)
    zeta = np.asarray(damping_ratio, dtype=float)
    _check_positive(w_n, 'natural_frequency_hz')
    _check_positive(zeta, 'damping_ratio')
    shape = np.broadcast_shapes(w_n.shape, zeta.shape)
    return (np.broadcast_to(w_n ** 2, shape).copy(),
            np.broadcast_to(2.0 * zeta * w_n, shape).copy())


def computed_torque_acceleration(q, qd, q_d, qd_d, qdd_d, kp, kd):
    """
    Return the commanded acceleration u = qdd_d - kd (qd - qd_d) - kp (q - q_d) (n,).

    Seed eq. 37; with an exact model the closed loop is qdd = u.  Arrays (n,) in joint
    units; kp (1/s^2) and kd (1/s) are (n,) or scalar.
    """
    e = np.asarray(q, dtype=float) - np.asarray(q_d, dtype=float)
    e_dot = np.asarray(qd, dtype=float) - np.asarray(qd_d, dtype=float)
    return (np.asarray(qdd_d, dtype=float) - np.asarray(kd, dtype=float) * e_dot
            - np.asarray(kp, dtype=float) * e)


def computed_torque(model_hat, q, qd, q_d, qd_d, qdd_d, kp, kd):
    """
    Return the computed-torque effort tau (3,), seed eq. 42.

    model_hat: the controller's estimate of the arm (an ArmModel, e.g. model.scaled(s)).
    q, qd: measured position (3,) and velocity (3,); q_d, qd_d, qdd_d: reference position,
    velocity and acceleration (3,) each.  kp, kd: outer-loop gains (3,) or scalar.
    tau = n^(q, qd) + B^(q) u with n^ = C^ qd + g^ and u from computed_torque_acceleration,
    evaluated as one Newton-Euler pass on the estimate, inverse_dynamics(model_hat, q, qd, u),
    which is n^ + B^ u by construction (B^ u and n^ separately cost four passes).
    """
    u = computed_torque_acceleration(q, qd, q_d, qd_d, qdd_d, kp, kd)
    return dynamics.inverse_dynamics(model_hat, np.asarray(q, dtype=float),
                                     np.asarray(qd, dtype=float), u)


def computed_torque_split(model_hat, q, qd, q_d, qd_d, qdd_d, kp, kd):
    """
    Return (tau (3,), b_hat (3, 3), n_hat (3,)): seed eq. 42 with its terms explicit.

    Same arguments as computed_torque; tau = n_hat + b_hat u.  For analysis and tests; the
    node uses computed_torque (one recursion).
    """
    u = computed_torque_acceleration(q, qd, q_d, qd_d, qdd_d, kp, kd)
    q = np.asarray(q, dtype=float)
    b_hat = dynamics.mass_matrix(model_hat, q)
    n_hat = dynamics.nonlinear_torques(model_hat, q, np.asarray(qd, dtype=float))
    return n_hat + b_hat @ u, b_hat, n_hat


def _check_positive(values, name):
    if not np.all(np.isfinite(values)) or np.any(values <= 0.0):
        raise ValueError(f'{name} must be finite and positive, got {np.ravel(values).tolist()}')
