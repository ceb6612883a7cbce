"""Kinematics of the five-frame DH chain driven by q = (yaw, pitch, insertion).

Standard DH, T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), with the parallelogram
constraints of the seed's Table 4: the DH joint values are affine in q, and the DH joint
rates are G qd with the constant coupling G (5, 3) of the model.  Everything is computed
in the base frame.  The forward (velocity and acceleration) pass of the Newton-Euler
recursion lives here too, batched over several motions at one configuration, so that the
dynamics and the Jacobian derivative share one implementation.
"""

import math

import numpy as np

# Index permutations for a cross product over the last axis.
_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])
_EZ = np.array([0.0, 0.0, 1.0])


class UnreachableError(ValueError):
    """A tip position that no configuration inside the model's joint limits reaches."""


def cross(a, b):
    """Return the cross product of (..., 3) arrays along the last axis."""
    return a[..., _I1] * b[..., _I2] - a[..., _I2] * b[..., _I1]


def dh_joint_values(model, q):
    """Return (theta (5,), d (5,)) of the DH table for actuated q (3,)."""
    dh = model.dh
    x = dh['G'] @ np.asarray(q, dtype=float)
    rev = dh['revolute']
    theta = dh['theta0'] + np.where(rev, x, 0.0)
    d = dh['d0'] + np.where(rev, 0.0, x)
    return theta, d


def frames(model, q):
    """Return (R (5, 3, 3), o (6, 3)): DH frame rotations 1..5 and origins 0..5, base frame."""
    dh = model.dh
    theta, d = dh_joint_values(model, q)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa, a = dh['cos_alpha'], dh['sin_alpha'], dh['a']
    rot = np.empty((5, 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 0, 2] = ct, -st * ca, st * sa
    rot[:, 1, 0], rot[:, 1, 1], rot[:, 1, 2] = st, ct * ca, -ct * sa
    rot[:, 2, 0], rot[:, 2, 1], rot[:, 2, 2] = 0.0, sa, ca
    trans = np.stack((a * ct, a * st, d), axis=1)
    R = np.empty((5, 3, 3))
    o = np.zeros((6, 3))
    R_prev = np.eye(3)
    for i in range(5):
        o[i + 1] = o[i] + R_prev @ trans[i]
        R_prev = R[i] = R_prev @ rot[i]
    return R, o


def link_transforms(model, q):
    """Return the five DH frames T_0i (5, 4, 4) in the base frame for q (3,)."""
    R, o = frames(model, q)
    T = np.zeros((5, 4, 4))
    T[:, :3, :3] = R
    T[:, :3, 3] = o[1:]
    T[:, 3, 3] = 1.0
    return T


def joint_axes(R):
    """Return z_0..z_4 (5, 3): the axis of DH joint i is z_{i-1}."""
    z = np.empty((5, 3))
    z[0] = _EZ
    z[1:] = R[:4, :, 2]
    return z


def tip_position(model, q):
    """Return the tool-tip position (3,) in m: the origin of DH frame 5."""
    return frames(model, q)[1][5]


def tip_pose(model, q):
    """Return (p (3,) m, R (3, 3)) of the tool-tip frame (DH frame 5) in the base frame."""
    R, o = frames(model, q)
    return o[5].copy(), R[4].copy()


def tip_jacobian(model, q):
    """Return the geometric tip Jacobian J (3, 3) with p_dot = J qd, built from the DH chain."""
    R, o = frames(model, q)
    z = joint_axes(R)
    rev = model.dh['revolute']
    cols = np.where(rev[:, None], cross(z, o[5] - o[:5]), z)   # (5, 3) DH-joint columns
    return cols.T @ model.dh['G']


def angular_jacobian(model, q):
    """Return J_omega (3, 3) with the tip's angular velocity omega = J_omega qd."""
    R, _ = frames(model, q)
    z = joint_axes(R) * model.dh['revolute'][:, None]
    return z.T @ model.dh['G']


def forward_pass(model, R, o, qd, qdd, base_acc):
    """Run the Newton-Euler forward recursion for k motions at one configuration.

    Parameters: R (5, 3, 3), o (6, 3) from frames(); qd, qdd (k, 3) actuated rates and
    accelerations; base_acc (k, 3) linear acceleration of the base (minus gravity to
    include gravity).  Return (omega, omega_dot, acc) each (k, 5, 3): angular velocity,
    angular acceleration of links 1..5 and linear acceleration of origins o_1..o_5.
    """
    dh = model.dh
    G, rev = dh['G'], dh['revolute']
    thd = qd @ G.T                              # (k, 5) DH joint rates
    thdd = qdd @ G.T
    z = joint_axes(R)                           # (5, 3)
    zrev = z * rev[:, None]
    w_inc = thd[:, :, None] * zrev              # (k, 5, 3)
    omega = np.cumsum(w_inc, axis=1)
    omega_prev = np.zeros_like(omega)
    omega_prev[:, 1:] = omega[:, :-1]
    omega_dot = np.cumsum(thdd[:, :, None] * zrev + cross(omega_prev, w_inc), axis=1)
    r = o[1:] - o[:-1]                          # (5, 3) o_{i-1} -> o_i
    pris = (~rev)[:, None]
    a_inc = (cross(omega_dot, r) + cross(omega, cross(omega, r))
             + pris * (thdd[:, :, None] * z + 2.0 * thd[:, :, None] * cross(omega, z)))
    acc = base_acc[:, None, :] + np.cumsum(a_inc, axis=1)
    return omega, omega_dot, acc


def tip_jacobian_dot_qd(model, q, qd):
    """Return J_dot qd (3,) in m/s^2: the tip acceleration at zero qdd and zero gravity."""
    R, o = frames(model, q)
    qd = np.asarray(qd, dtype=float).reshape(1, 3)
    zero = np.zeros((1, 3))
    return forward_pass(model, R, o, qd, zero, zero)[2][0, 4].copy()


def manipulability(model, q):
    """Return |det J_tip| (m^2): q3^2 |cos q2| for this arm; zero at a singularity."""
    return abs(float(np.linalg.det(tip_jacobian(model, q))))


def singularity_margins(model, q):
    """Return (insertion m, |cos pitch|): the two factors of det J_tip = q3^2 cos q2.

    The arm is singular at q3 = 0 (tip at the remote centre of motion) and at cos q2 = 0
    (instrument along the yaw axis); each margin is checked against its own threshold.
    """
    return abs(float(q[2])), abs(math.cos(float(q[1])))


def inverse_kinematics(model, p, q_near=None, tol=1e-9):
    """Return q (3,) placing the tip at p (3,) m, in the branch q3 > 0, |q2| < pi/2.

    Closed form from p = q3 (-cos q1 cos q2, -sin q1 cos q2, sin q2).  When q_near (3,)
    is given, q1 is taken on the 2 pi branch nearest q_near[0] (continuity along a path).
    Raises UnreachableError when p is the remote centre of motion, on the yaw axis, or when
    the solution leaves the model's joint limits (by more than tol).
    """
    p = np.asarray(p, dtype=float).reshape(3)
    if not np.all(np.isfinite(p)):
        raise UnreachableError(f'tip position {p.tolist()} is not finite')
    q3 = float(np.linalg.norm(p))
    horizontal = math.hypot(p[0], p[1])
    if q3 < 1e-12:
        raise UnreachableError('tip position is the remote centre of motion (q3 = 0): singular')
    if horizontal < 1e-12:
        raise UnreachableError(f'tip position {p.tolist()} lies on the yaw axis (cos q2 = 0): '
                               'singular')
    q1 = math.atan2(-p[1], -p[0])
    if q_near is not None:
        q1 += 2.0 * math.pi * round((float(q_near[0]) - q1) / (2.0 * math.pi))
    q = np.array([q1, math.atan2(p[2], horizontal), q3])
    violations = limit_violations(model, q, tol)
    if violations:
        raise UnreachableError(f'tip position {p.tolist()} needs q = {q.tolist()}: '
                               + '; '.join(violations))
    return q


def limit_violations(model, q, tol=0.0):
    """Return human-readable joint-limit violations of q (3,) (empty list when inside)."""
    out = []
    for i, name in enumerate(model.joint_names):
        if q[i] < model.q_min[i] - tol:
            out.append(f'{name} = {q[i]:.6g} below its lower limit {model.q_min[i]:g}')
        elif q[i] > model.q_max[i] + tol:
            out.append(f'{name} = {q[i]:.6g} above its upper limit {model.q_max[i]:g}')
    return out


def check_configuration(model, q, min_insertion_m=0.0, min_cos_pitch=0.0):
    """Return the list of problems of q (3,): joint limits and closeness to a singularity."""
    problems = limit_violations(model, q)
    insertion, cos_pitch = singularity_margins(model, q)
    if insertion < min_insertion_m:
        problems.append(f'insertion {insertion:.4g} m is within {min_insertion_m:g} m of the '
                        'remote-centre singularity')
    if cos_pitch < min_cos_pitch:
        problems.append(f'|cos pitch| = {cos_pitch:.3g} is below {min_cos_pitch:g} '
                        '(near the yaw-axis singularity)')
    return problems
