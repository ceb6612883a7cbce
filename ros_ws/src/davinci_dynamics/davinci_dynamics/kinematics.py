"""
Kinematics of the five-frame DH chain driven by q = (yaw, pitch, insertion).

Standard DH, T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), with the parallelogram
constraints of the seed's Table 4: the DH joint values are affine in q, and the DH joint
rates are G qd with the constant coupling G (5, 3) of the model.  Everything is computed
in the base frame.  The forward (velocity and acceleration) pass of the Newton-Euler
recursion lives here too, so that the dynamics and the Jacobian derivative share one
implementation.

The chain has five links and three joints: numpy's per-call overhead would dominate such
tiny arrays, so the hot paths (_chain, _forward) run on Python floats, with the model's
constants converted once per model (_constants) and the DH rotations applied through their
fixed structure.  The public functions return numpy arrays as before.
"""

import math
import weakref

import numpy as np

# Index permutations for a cross product over the last axis.
_I1 = np.array([1, 2, 0])
_I2 = np.array([2, 0, 1])
_EZ = np.array([0.0, 0.0, 1.0])
_ZERO3 = (0.0, 0.0, 0.0)
_ZERO5 = (0.0,) * 5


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


class _Constants:
    """
    The model's constant data (model.dh, gravity) as Python floats, built once per model.

    rows: per DH row (G row (3,), revolute, theta0, d0, a, cos alpha, sin alpha);
    G_rows (5 x 3) and G_cols (3 x 5) of the coupling; revolute (5,); gravity (3,) in
    m/s^2; links: per link (mass, COM (3) in the link frame, Ixx, Ixy, Ixz, Iyy, Iyz, Izz
    about the COM in the link axes, whether those axes are principal), flat.
    """

    __slots__ = ('rows', 'G_rows', 'G_cols', 'revolute', 'gravity', 'links')

    def __init__(self, model):
        dh = model.dh
        self.G_rows = tuple(tuple(row) for row in dh['G'].tolist())
        self.G_cols = tuple(zip(*self.G_rows))
        self.revolute = tuple(bool(r) for r in dh['revolute'])
        self.rows = tuple(zip(self.G_rows, self.revolute, dh['theta0'].tolist(),
                              dh['d0'].tolist(), dh['a'].tolist(), dh['cos_alpha'].tolist(),
                              dh['sin_alpha'].tolist()))
        self.gravity = tuple(np.asarray(model.gravity, dtype=float).tolist())
        self.links = tuple(
            (m, *c, i[0][0], i[0][1], i[0][2], i[1][1], i[1][2], i[2][2],
             not (i[0][1] or i[0][2] or i[1][2]))
            for m, c, i in zip(dh['masses'].tolist(), dh['coms'].tolist(),
                               dh['inertias'].tolist()))


_CONSTANTS = {}   # id(model) -> (weak reference to the model, _Constants)


def _constants(model):
    """Return the _Constants of model, cached while the model lives (models are frozen)."""
    key = id(model)
    entry = _CONSTANTS.get(key)
    if entry is not None and entry[0]() is model:
        return entry[1]
    consts = _Constants(model)

    def forget(ref, key=key):
        if _CONSTANTS.get(key, (None,))[0] is ref:
            del _CONSTANTS[key]

    _CONSTANTS[key] = (weakref.ref(model, forget), consts)
    return consts


def _floats(x):
    """Return the entries of a (3,) array or sequence as a list of Python floats."""
    if isinstance(x, np.ndarray):
        return x.ravel().tolist()
    return [float(v) for v in x]


def _chain(model, q):
    """
    Return (consts, axes, origins, joints) of the DH chain at q (3,), in Python floats.

    axes[i] = (x, y, z) (9,): the base-frame axes of DH frame i + 1 (the columns of R_0,i+1);
    origins[i] (3,): origin o_i, i = 0..5; joints[i] = (revolute, z_i (3), o_i+1 - o_i (3)):
    the axis of DH joint i + 1 and the vector to the next origin, as _forward reads them.
    Each frame follows from the previous one through the fixed structure of Rz(theta) Rx(alpha):
    x = ct X + st Y, y' = ct Y - st X, y = ca y' + sa Z, z = ca Z - sa y', and
    o = O + a x + d Z, with (X, Y, Z, O) the previous frame.
    """
    consts = _constants(model)
    q0, q1, q2 = _floats(q)
    Xx, Xy, Xz, Yx, Yy, Yz, Zx, Zy, Zz = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
    Ox = Oy = Oz = 0.0
    axes = []
    origins = [_ZERO3]
    joints = []
    for (g0, g1, g2), rev, theta0, d0, a, ca, sa in consts.rows:
        x = g0 * q0 + g1 * q1 + g2 * q2
        if rev:
            theta, d = theta0 + x, d0
        else:
            theta, d = theta0, d0 + x
        try:
            ct, st = math.cos(theta), math.sin(theta)
        except ValueError:   # theta = +-inf: nan as numpy gives, for a diverged state
            ct = st = math.nan
        xx, xy, xz = ct * Xx + st * Yx, ct * Xy + st * Yy, ct * Xz + st * Yz
        px, py, pz = ct * Yx - st * Xx, ct * Yy - st * Xy, ct * Yz - st * Xz
        rx, ry, rz = a * xx + d * Zx, a * xy + d * Zy, a * xz + d * Zz
        joints.append((rev, Zx, Zy, Zz, rx, ry, rz))
        Ox, Oy, Oz = Ox + rx, Oy + ry, Oz + rz
        origins.append((Ox, Oy, Oz))
        Xx, Xy, Xz = xx, xy, xz
        if sa:
            Yx, Yy, Yz, Zx, Zy, Zz = (ca * px + sa * Zx, ca * py + sa * Zy, ca * pz + sa * Zz,
                                      ca * Zx - sa * px, ca * Zy - sa * py, ca * Zz - sa * pz)
        else:   # Rx(alpha) = diag(1, ca, ca)
            Yx, Yy, Yz, Zx, Zy, Zz = ca * px, ca * py, ca * pz, ca * Zx, ca * Zy, ca * Zz
        axes.append((Xx, Xy, Xz, Yx, Yy, Yz, Zx, Zy, Zz))
    return consts, axes, origins, joints


def frames(model, q):
    """Return (R (5, 3, 3), o (6, 3)): DH frame rotations 1..5 and origins 0..5, base frame."""
    _, axes, origins, _ = _chain(model, q)
    return np.array(axes).reshape(5, 3, 3).transpose(0, 2, 1).copy(), np.array(origins)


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
    return np.array(_chain(model, q)[2][5])


def tip_pose(model, q):
    """Return (p (3,) m, R (3, 3)) of the tool-tip frame (DH frame 5) in the base frame."""
    _, axes, origins, _ = _chain(model, q)
    return np.array(origins[5]), np.array(axes[4]).reshape(3, 3).T.copy()


def tip_jacobian(model, q):
    """
    Return the geometric tip Jacobian J (3, 3) with p_dot = J qd, built from the DH chain.

    DH joint i moves the tip by z_{i-1} x (o_5 - o_{i-1}) per unit rate when revolute and by
    z_{i-1} when prismatic; the DH rates are G qd.
    """
    consts, _, origins, joints = _chain(model, q)
    px, py, pz = origins[5]
    cols = []
    for (rev, zx, zy, zz, _, _, _), (ox, oy, oz) in zip(joints, origins):
        if rev:
            dx, dy, dz = px - ox, py - oy, pz - oz
            cols.append((zy * dz - zz * dy, zz * dx - zx * dz, zx * dy - zy * dx))
        else:
            cols.append((zx, zy, zz))
    return _project_columns(cols, consts.G_cols)


def angular_jacobian(model, q):
    """Return J_omega (3, 3) with the tip's angular velocity omega = J_omega qd."""
    consts, _, _, joints = _chain(model, q)
    cols = [joint[1:4] if joint[0] else _ZERO3 for joint in joints]
    return _project_columns(cols, consts.G_cols)


def _project_columns(cols, G_cols):
    """Return the (3, 3) array sum_i cols[i] G[i, :]: DH-joint columns onto actuated ones."""
    return np.array([[sum(c[r] * g for c, g in zip(cols, gcol)) for gcol in G_cols]
                     for r in range(3)])


def _forward(joints, thd, thdd, base_acc, start=0):
    """
    Run the Newton-Euler forward recursion for one motion (seed eqs. 7-9), base frame.

    joints: from _chain; thd, thdd (5,): DH joint rates and accelerations; base_acc (3,):
    linear acceleration of the base (minus gravity to include gravity).  Links before
    `start` must be at rest (zero base_acc and zero joint motion up to there): they are
    skipped.  Return [(omega, omega_dot, acc) (9,)] of links start+1..5, with
    omega_i = omega_{i-1} + thd_i z_{i-1} and
    omega_dot_i = omega_dot_{i-1} + thdd_i z_{i-1} + omega_{i-1} x thd_i z_{i-1} (revolute;
    unchanged across a prismatic joint), and for r_i = o_i - o_{i-1}
    acc_i = acc_{i-1} + omega_dot_i x r_i + omega_i x (omega_i x r_i)
    (+ thdd_i z_{i-1} + 2 thd_i omega_i x z_{i-1} across a prismatic joint).
    When every rate is zero (the columns of the mass matrix) the velocity products vanish
    and are not formed.
    """
    moving = any(thd)
    wx = wy = wz = ex = ey = ez = 0.0
    ax, ay, az = base_acc
    out = []
    for i in range(start, 5):
        rev, zx, zy, zz, rx, ry, rz = joints[i]
        s, sdd = thd[i], thdd[i]
        if rev:
            if moving:
                ex, ey, ez = (ex + sdd * zx + s * (wy * zz - wz * zy),
                              ey + sdd * zy + s * (wz * zx - wx * zz),
                              ez + sdd * zz + s * (wx * zy - wy * zx))
                wx, wy, wz = wx + s * zx, wy + s * zy, wz + s * zz
            else:
                ex, ey, ez = ex + sdd * zx, ey + sdd * zy, ez + sdd * zz
        ax += ey * rz - ez * ry
        ay += ez * rx - ex * rz
        az += ex * ry - ey * rx
        if moving:
            ux, uy, uz = wy * rz - wz * ry, wz * rx - wx * rz, wx * ry - wy * rx
            ax += wy * uz - wz * uy
            ay += wz * ux - wx * uz
            az += wx * uy - wy * ux
        if not rev:
            ax += sdd * zx
            ay += sdd * zy
            az += sdd * zz
            if moving:
                s2 = 2.0 * s
                ax += s2 * (wy * zz - wz * zy)
                ay += s2 * (wz * zx - wx * zz)
                az += s2 * (wx * zy - wy * zx)
        out.append((wx, wy, wz, ex, ey, ez, ax, ay, az))
    return out


def _dh_rates(G_rows, qd):
    """Return the five DH joint rates G qd for actuated qd (3,) (Python floats)."""
    q0, q1, q2 = qd
    if not (q0 or q1 or q2):
        return _ZERO5
    return [g0 * q0 + g1 * q1 + g2 * q2 for g0, g1, g2 in G_rows]


def forward_pass(model, R, o, qd, qdd, base_acc):
    """
    Run the Newton-Euler forward recursion for k motions at one configuration.

    Parameters: R (5, 3, 3), o (6, 3) from frames(); qd, qdd (k, 3) actuated rates and
    accelerations; base_acc (k, 3) linear acceleration of the base (minus gravity to
    include gravity).  Return (omega, omega_dot, acc) each (k, 5, 3): angular velocity,
    angular acceleration of links 1..5 and linear acceleration of origins o_1..o_5.
    """
    consts = _constants(model)
    o = np.asarray(o, dtype=float)
    joints = [(rev, *z, *r) for rev, z, r in zip(
        consts.revolute, joint_axes(np.asarray(R, dtype=float)).tolist(),
        (o[1:] - o[:-1]).tolist())]
    rows = np.broadcast_arrays(*(np.asarray(x, dtype=float).reshape(-1, 3)
                                 for x in (qd, qdd, base_acc)))
    states = [_forward(joints, _dh_rates(consts.G_rows, v), _dh_rates(consts.G_rows, a), g)
              for v, a, g in zip(*(r.tolist() for r in rows))]
    out = np.array(states).reshape(-1, 5, 3, 3)   # (k, link, quantity, xyz)
    return out[:, :, 0].copy(), out[:, :, 1].copy(), out[:, :, 2].copy()


def tip_jacobian_dot_qd(model, q, qd):
    """Return J_dot qd (3,) in m/s^2: the tip acceleration at zero qdd and zero gravity."""
    consts, _, _, joints = _chain(model, q)
    thd = _dh_rates(consts.G_rows, _floats(qd))
    return np.array(_forward(joints, thd, _ZERO5, _ZERO3)[-1][6:])


def manipulability(model, q):
    """Return |det J_tip| (m^2): q3^2 |cos q2| for this arm; zero at a singularity."""
    return abs(float(np.linalg.det(tip_jacobian(model, q))))


def singularity_margins(model, q):
    """
    Return (insertion m, |cos pitch|): the two factors of det J_tip = q3^2 cos q2.

    The arm is singular at q3 = 0 (tip at the remote centre of motion) and at cos q2 = 0
    (instrument along the yaw axis); each margin is checked against its own threshold.
    """
    return abs(float(q[2])), abs(math.cos(float(q[1])))


def inverse_kinematics(model, p, q_near=None, tol=1e-9):
    """
    Return q (3,) placing the tip at p (3,) m, in the branch q3 > 0, |q2| < pi/2.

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
