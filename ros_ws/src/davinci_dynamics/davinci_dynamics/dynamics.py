"""
Newton-Euler dynamics of the arm: B(q) qdd + C(q, qd) qd + g(q) = tau.

One recursion drives everything (seed eqs. 7-17).  The five DH joints move with rates
G qd (parallelogram coupling, design §3); the recursion runs on that 5-link chain and the
five joint torques are projected onto the three actuated joints with G^T (virtual work).
The recursion is batched: k motions at one configuration go through it together, so
B (unit qdd columns, zero qd, zero gravity, seed eq. 15), n = C qd + g and inverse dynamics
are specialised calls of the same function, and forward dynamics costs one call and one
3x3 Cholesky solve.

The recursion (_recursion) is the seed's eqs. 7-13 with every vector in the base frame
(each equation multiplied by R_0i), so that a link's inertia is rotated once per
configuration rather than once per motion.  For link i = 1..5, with z_{i-1} the axis of
DH joint i, r_i = o_i - o_{i-1}, c_i = R_0i r_i,Ci the COM offset, p_Ci = o_i + c_i and
I_i = R_0i I_i^i R_0i^T:

* eqs. 7-9, forward (kinematics._forward): angular velocity omega_i, angular acceleration
  omega_dot_i and acceleration a_i of the origin o_i, from the base (a_0 = -gravity);
* eq. 10: a_Ci = a_i + omega_dot_i x c_i + omega_i x (omega_i x c_i);
* eq. 11: f_i = m_i a_Ci + f_{i+1}, i.e. f_i = sum_{j >= i} F_j with F_j = m_j a_Cj;
* eq. 12: the moment about o_{i-1}, mu_i = M_i - o_{i-1} x f_i, where
  M_i = sum_{j >= i} (N_j + p_Cj x F_j) is the moment about the base origin and
  N_j = I_j omega_dot_j + omega_j x (I_j omega_j);
* eq. 13: tau_i = z_{i-1} . mu_i = z_{i-1} . M_i - f_i . (z_{i-1} x o_{i-1}) (revolute),
  tau_i = z_{i-1} . f_i (prismatic).

Two exact specialisations keep the batch cheap: a motion with zero rates (the columns of
B, gravity) forms no velocity product, since omega = 0 makes them vanish; and a motion
with zero gravity whose first s DH joints neither move nor accelerate (the unit qdd of
pitch starts at DH joint 2, that of insertion at DH joint 5) leaves links 1..s at rest
with no inertial force, so its recursion starts at link s + 1 (the backward pass still
gives the torque of every joint).  The chain is so small that numpy's per-call overhead
would dominate: the recursion runs on Python floats, with the model's constants converted
once per model (kinematics._constants); the public functions take and return numpy arrays.
"""

from dataclasses import dataclass
import itertools
import math

import numpy as np

from .kinematics import _chain, _dh_rates, _floats, _forward, _ZERO3, _ZERO5


def _configuration(model, q):
    """
    Return (consts, joints, bodies, levers): what the recursion needs at configuration q.

    joints: from kinematics._chain; bodies[i] for link i + 1: (m, c, p_C, I) flat (13,),
    with c = R_0i r_i,Ci, p_C = o_i + c and I = (Ixx, Ixy, Ixz, Iyy, Iyz, Izz) of
    R_0i I_i^i R_0i^T about the COM; levers: per DH joint from the last to the first,
    (revolute, z_{i-1}, z_{i-1} x o_{i-1}) flat (7,), for the torques of eq. 13.  All in the
    base frame.
    """
    consts, axes, origins, joints = _chain(model, q)
    bodies = []
    levers = []
    for (ux, uy, uz, vx, vy, vz, wx, wy, wz), (ox, oy, oz), (qx, qy, qz), \
            (rev, zx, zy, zz, _, _, _), (m, c0, c1, c2, a, b, c, d, e, f, principal) in zip(
                axes, origins, origins[1:], joints, consts.links):
        cx, cy, cz = (c0 * ux + c1 * vx + c2 * wx, c0 * uy + c1 * vy + c2 * wy,
                      c0 * uz + c1 * vz + c2 * wz)
        # columns k0, k1, k2 of R I, then R I R^T = k0 u^T + k1 v^T + k2 w^T (symmetric)
        if principal:   # the products of inertia vanish
            k0x, k0y, k0z = a * ux, a * uy, a * uz
            k1x, k1y, k1z = d * vx, d * vy, d * vz
            k2x, k2y, k2z = f * wx, f * wy, f * wz
        else:
            k0x, k0y, k0z = (a * ux + b * vx + c * wx, a * uy + b * vy + c * wy,
                             a * uz + b * vz + c * wz)
            k1x, k1y, k1z = (b * ux + d * vx + e * wx, b * uy + d * vy + e * wy,
                             b * uz + d * vz + e * wz)
            k2x, k2y, k2z = (c * ux + e * vx + f * wx, c * uy + e * vy + f * wy,
                             c * uz + e * vz + f * wz)
        bodies.append((m, cx, cy, cz, qx + cx, qy + cy, qz + cz,
                       k0x * ux + k1x * vx + k2x * wx, k0x * uy + k1x * vy + k2x * wy,
                       k0x * uz + k1x * vz + k2x * wz, k0y * uy + k1y * vy + k2y * wy,
                       k0y * uz + k1y * vz + k2y * wz, k0z * uz + k1z * vz + k2z * wz))
        levers.append((rev, zx, zy, zz, zy * oz - zz * oy, zz * ox - zx * oz, zx * oy - zy * ox))
    levers.reverse()
    return consts, joints, bodies, levers


def _recursion(configuration, motions):
    """
    Run the Newton-Euler recursion (seed eqs. 7-13) for motions at one configuration.

    configuration: from _configuration; motions: (thd (5,), thdd (5,), a_0 (3,)) with the
    DH joint rates and accelerations and the base acceleration (minus gravity).  Return the
    actuated torques G^T tau_dh, one list (3,) per motion.
    """
    consts, joints, bodies, levers = configuration
    out = []
    for thd, thdd, base_acc in motions:
        start = 0   # links 1..start at rest: no gravity, DH joints 1..start still
        if not any(base_acc):
            while start < 5 and not (thd[start] or thdd[start]):
                start += 1
        moving = any(thd)
        wrenches = []   # (F, M) of links start+1..5: force, moment about the base origin
        for (wx, wy, wz, ex, ey, ez, ax, ay, az), \
                (m, cx, cy, cz, px, py, pz, ixx, ixy, ixz, iyy, iyz, izz) in zip(
                    _forward(joints, thd, thdd, base_acc, start), bodies[start:]):
            # eq. 10 (COM acceleration a_C), Euler's N = I omega_dot + omega x I omega
            gx, gy, gz = ax + ey * cz - ez * cy, ay + ez * cx - ex * cz, az + ex * cy - ey * cx
            nx = ixx * ex + ixy * ey + ixz * ez
            ny = ixy * ex + iyy * ey + iyz * ez
            nz = ixz * ex + iyz * ey + izz * ez
            if moving:
                ux, uy, uz = wy * cz - wz * cy, wz * cx - wx * cz, wx * cy - wy * cx
                gx += wy * uz - wz * uy
                gy += wz * ux - wx * uz
                gz += wx * uy - wy * ux
                hx = ixx * wx + ixy * wy + ixz * wz
                hy = ixy * wx + iyy * wy + iyz * wz
                hz = ixz * wx + iyz * wy + izz * wz
                nx += wy * hz - wz * hy
                ny += wz * hx - wx * hz
                nz += wx * hy - wy * hx
            fx, fy, fz = m * gx, m * gy, m * gz
            wrenches.append((fx, fy, fz, nx + py * fz - pz * fy, ny + pz * fx - px * fz,
                             nz + px * fy - py * fx))
        # backward, joint 5 to joint 1: suffix sums f_i, M_i and the torques (eqs. 11-13)
        fx = fy = fz = mx = my = mz = 0.0
        tau = []
        for rev, zx, zy, zz, lx, ly, lz in levers:
            if wrenches:
                Fx, Fy, Fz, Mx, My, Mz = wrenches.pop()
                fx, fy, fz, mx, my, mz = fx + Fx, fy + Fy, fz + Fz, mx + Mx, my + My, mz + Mz
            if rev:
                tau.append(mx * zx + my * zy + mz * zz - (fx * lx + fy * ly + fz * lz))
            else:
                tau.append(fx * zx + fy * zy + fz * zz)
        t4, t3, t2, t1, t0 = tau   # G^T tau_dh (virtual work)
        out.append([g0 * t0 + g1 * t1 + g2 * t2 + g3 * t3 + g4 * t4
                    for g0, g1, g2, g3, g4 in consts.G_cols])
    return out


def _motion(consts, qd, qdd, gravity):
    """Return the recursion's motion for actuated qd, qdd (3,) and gravity (3,) (floats)."""
    return (_dh_rates(consts.G_rows, qd), _dh_rates(consts.G_rows, qdd),
            (-gravity[0], -gravity[1], -gravity[2]))


def _unit_columns(consts):
    """Return the motions of B's columns: unit actuated qdd, zero qd, zero gravity."""
    return [(_ZERO5, col, _ZERO3) for col in consts.G_cols]


def newton_euler(model, q, qd, qdd, gravity):
    """
    Return actuated torques (k, 3) for k motions at configuration q (3,).

    qd, qdd: (k, 3) actuated rates (rad/s, m/s) and accelerations; gravity: (k, 3) gravity
    vector per motion in m/s^2 (zeros to leave it out).  Each row of the result is
    G^T tau_dh, with tau_dh the torques/forces of the five DH joints.
    """
    config = _configuration(model, q)
    consts = config[0]
    rows = np.broadcast_arrays(*(np.asarray(x, dtype=float).reshape(-1, 3)
                                 for x in (qd, qdd, gravity)))
    motions = [_motion(consts, v, a, g) for v, a, g in zip(*(r.tolist() for r in rows))]
    return np.array(_recursion(config, motions)).reshape(-1, 3)


def inverse_dynamics(model, q, qd, qdd):
    """Return tau (3,) in N m, N m, N that produces qdd (3,) at state (q, qd), with gravity."""
    config = _configuration(model, q)
    consts = config[0]
    motion = _motion(consts, _floats(qd), _floats(qdd), consts.gravity)
    return np.array(_recursion(config, [motion])[0])


def mass_matrix(model, q):
    """Return B(q) (3, 3): columns of Newton-Euler with unit qdd, zero qd, zero gravity."""
    config = _configuration(model, q)
    consts = config[0]
    return np.array(_recursion(config, _unit_columns(consts))).T


def velocity_torques(model, q, qd):
    """Return C(q, qd) qd (3,): Newton-Euler with the rates, zero qdd and zero gravity."""
    config = _configuration(model, q)
    consts = config[0]
    motion = _motion(consts, _floats(qd), _ZERO3, _ZERO3)
    return np.array(_recursion(config, [motion])[0])


def gravity_torques(model, q):
    """Return g(q) (3,): Newton-Euler at rest with gravity only."""
    config = _configuration(model, q)
    consts = config[0]
    motion = _motion(consts, _ZERO3, _ZERO3, consts.gravity)
    return np.array(_recursion(config, [motion])[0])


def nonlinear_torques(model, q, qd):
    """Return n(q, qd) = C(q, qd) qd + g(q) (3,): Newton-Euler at zero qdd."""
    config = _configuration(model, q)
    consts = config[0]
    motion = _motion(consts, _floats(qd), _ZERO3, consts.gravity)
    return np.array(_recursion(config, [motion])[0])


def _bias_and_columns(model, q, qd):
    """Return (n, b0, b1, b2): n (3,) and the columns of B (3,) from one batched call."""
    config = _configuration(model, q)
    consts = config[0]
    motions = [_motion(consts, _floats(qd), _ZERO3, consts.gravity)] + _unit_columns(consts)
    return _recursion(config, motions)


def mass_matrix_and_bias(model, q, qd):
    """Return (B (3, 3), n (3,)) from one batched Newton-Euler call."""
    n, *columns = _bias_and_columns(model, q, qd)
    return np.array(columns).T, np.array(n)


def forward_dynamics(model, q, qd, tau):
    """Return qdd (3,) solving B(q) qdd = tau - n(q, qd); tau (3,) in N m, N m, N."""
    (n0, n1, n2), (b00, b10, b20), (_, b11, b21), (_, _, b22) = _bias_and_columns(model, q, qd)
    t0, t1, t2 = _floats(tau)
    return np.array(_cholesky_solve3(b00, b10, b11, b20, b21, b22, t0 - n0, t1 - n1, t2 - n2))


def solve_spd3(B, rhs):
    """
    Solve B x = rhs for a symmetric positive definite 3x3 B by Cholesky (no inverse).

    Only the lower triangle of B is read; a B that is not positive definite gives nan.
    """
    (b00, _, _), (b10, b11, _), (b20, b21, b22) = np.asarray(B, dtype=float).tolist()
    return np.array(_cholesky_solve3(b00, b10, b11, b20, b21, b22, *_floats(rhs)))


def _pivot(x):
    """Return sqrt(x) for a Cholesky pivot x > 0, nan otherwise (numpy's float semantics)."""
    return math.sqrt(x) if x > 0.0 else math.nan


def _cholesky_solve3(b00, b10, b11, b20, b21, b22, r0, r1, r2):
    """Return x (3,) solving B x = r, B = L L^T from its lower triangle: L y = r, L^T x = y."""
    l00 = _pivot(b00)
    l10 = b10 / l00
    l20 = b20 / l00
    l11 = _pivot(b11 - l10 * l10)
    l21 = (b21 - l20 * l10) / l11
    l22 = _pivot(b22 - l20 * l20 - l21 * l21)
    y0 = r0 / l00
    y1 = (r1 - l10 * y0) / l11
    y2 = (r2 - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    return x0, x1, x2


def kinetic_energy(model, q, qd):
    """Return the kinetic energy 0.5 qd^T B(q) qd in J."""
    v = _floats(qd)
    config = _configuration(model, q)
    consts = config[0]
    columns = _recursion(config, _unit_columns(consts))
    return 0.5 * sum(vr * sum(b[r] * vc for b, vc in zip(columns, v)) for r, vr in enumerate(v))


def potential_energy(model, q):
    """Return the gravitational potential energy -sum m_i g . p_ci in J (zero at the base)."""
    consts, axes, origins, _ = _chain(model, q)
    g0, g1, g2 = consts.gravity
    total = 0.0
    for (ux, uy, uz, vx, vy, vz, wx, wy, wz), (ox, oy, oz), link in zip(
            axes, origins[1:], consts.links):
        m, c0, c1, c2 = link[:4]
        total += m * (g0 * (ox + c0 * ux + c1 * vx + c2 * wx)
                      + g1 * (oy + c0 * uy + c1 * vy + c2 * wy)
                      + g2 * (oz + c0 * uz + c1 * vz + c2 * wz))
    return -total


@dataclass(frozen=True)
class WorstCaseInertia:
    """Result of worst_case_inertia: B_max,ii (3,) and the maximizing configurations (3, 3)."""

    b_max: np.ndarray
    q_argmax: np.ndarray
    q3_nominal: float = None

    def describe(self, joint_names):
        """Return one line per joint: value and maximizing configuration."""
        return [f'B_max[{name}] = {self.b_max[i]:.6g} at q = '
                f'{np.array2string(self.q_argmax[i], precision=4)}'
                for i, name in enumerate(joint_names)]


def inertia_search_box(model, q3_nominal=None):
    """
    Return (lo (3,), hi (3,), fixed_q3) of the box that inertia searches cover.

    A revolute joint without finite limits (or with more than a turn) is searched over one
    turn; an unbounded insertion is fixed at q3_nominal (default model.q3_nominal, the
    seed's 0.5 m), and passing q3_nominal fixes a bounded insertion too (the seed's
    procedure).  fixed_q3 is None when the insertion is searched over its limits.
    """
    lo = np.array(model.q_min, dtype=float)
    hi = np.array(model.q_max, dtype=float)
    for i in range(2):
        finite = np.isfinite(lo[i]) and np.isfinite(hi[i])
        if not finite or hi[i] - lo[i] > 2 * np.pi:
            mid = 0.5 * (lo[i] + hi[i]) if finite else 0.0
            lo[i], hi[i] = mid - np.pi, mid + np.pi
    fixed_q3 = q3_nominal
    if fixed_q3 is None and not (np.isfinite(lo[2]) and np.isfinite(hi[2])):
        fixed_q3 = model.q3_nominal
    if fixed_q3 is not None:
        lo[2] = hi[2] = float(fixed_q3)
    return lo, hi, fixed_q3


def box_axes(lo, hi, grid):
    """Return per-joint grids of `grid` points over [lo, hi] (one point where lo == hi)."""
    return [np.linspace(lo[i], hi[i], grid) if hi[i] > lo[i] else np.array([lo[i]])
            for i in range(len(lo))]


def worst_case_inertia(model, q3_nominal=None, grid=9, refine=40):
    """
    Return B_max,ii = max of B_ii(q) over the joint-limit box, and where it is reached.

    The box is inertia_search_box(model, q3_nominal).  The search is a grid of `grid`
    points per joint followed by a shrinking coordinate search (`refine` rounds) from the
    best grid point of each B_ii.
    """
    lo, hi, fixed_q3 = inertia_search_box(model, q3_nominal)
    axes = box_axes(lo, hi, grid)
    best_val = np.full(3, -np.inf)
    best_q = np.zeros((3, 3))
    tol = 1e-12

    def better(value, q, best, q_best):
        # strictly larger, or equal within tol and nearer home (B_ii often ignores a joint)
        return value > best + tol * abs(best) or (
            value >= best - tol * abs(best) and np.linalg.norm(q) < np.linalg.norm(q_best))

    for q in itertools.product(*axes):
        q = np.array(q)
        diag = np.diag(mass_matrix(model, q))
        for j in range(3):
            if best_val[j] == -np.inf or better(diag[j], q, best_val[j], best_q[j]):
                best_val[j], best_q[j] = diag[j], q
    for j in range(3):
        q = best_q[j].copy()
        step = (hi - lo) / (grid - 1 if grid > 1 else 1)
        val = best_val[j]
        for _ in range(refine):
            improved = False
            for i in range(3):
                if hi[i] <= lo[i]:
                    continue
                for sign in (-1.0, 1.0):
                    cand = q.copy()
                    cand[i] = np.clip(q[i] + sign * step[i], lo[i], hi[i])
                    v = mass_matrix(model, cand)[j, j]
                    if better(v, cand, val, q):
                        q, val, improved = cand, v, True
            if not improved:
                step = step / 2.0
        best_val[j], best_q[j] = val, q
    return WorstCaseInertia(b_max=best_val, q_argmax=best_q, q3_nominal=fixed_q3)
