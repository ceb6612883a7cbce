"""Newton-Euler dynamics of the arm: B(q) qdd + C(q, qd) qd + g(q) = tau.

One recursion drives everything (seed eqs. 7-17).  The five DH joints move with rates
G qd (parallelogram coupling, design §3); the recursion runs on that 5-link chain and the
five joint torques are projected onto the three actuated joints with G^T (virtual work).
The recursion is batched: k motions at one configuration go through it together, so
B (unit qdd columns, zero qd, zero gravity, seed eq. 15), n = C qd + g and inverse dynamics
are specialised calls of the same function, and forward dynamics costs one call and one
3x3 solve.
"""

from dataclasses import dataclass
import itertools

import numpy as np

from .kinematics import cross, forward_pass, frames, joint_axes


def newton_euler(model, q, qd, qdd, gravity):
    """Return actuated torques (k, 3) for k motions at configuration q (3,).

    qd, qdd: (k, 3) actuated rates (rad/s, m/s) and accelerations; gravity: (k, 3) gravity
    vector per motion in m/s^2 (zeros to leave it out).  Each row of the result is
    G^T tau_dh, with tau_dh the torques/forces of the five DH joints.
    """
    dh = model.dh
    R, o = frames(model, q)
    omega, omega_dot, acc = forward_pass(model, R, o, qd, qdd, -gravity)
    z = joint_axes(R)
    c = np.einsum('ijk,ik->ij', R, dh['coms'])            # COM offsets in the base frame (5, 3)
    inertia = R @ dh['inertias'] @ R.transpose(0, 2, 1)   # about the COM, base axes (5, 3, 3)
    acc_c = acc + cross(omega_dot, c) + cross(omega, cross(omega, c))
    force = dh['masses'][:, None] * acc_c                  # (k, 5, 3) m_i a_ci
    moment = (inertia @ omega_dot[..., None])[..., 0] + cross(
        omega, (inertia @ omega[..., None])[..., 0])       # (k, 5, 3) about the COM
    # Backward recursion as suffix sums: f_i = sum_{j>=i} F_j, and the moment about o_{i-1}
    # mu_i = sum_{j>=i} (N_j + p_cj x F_j) - o_{i-1} x f_i.
    p_c = o[1:] + c
    f = np.cumsum(force[:, ::-1], axis=1)[:, ::-1]
    mu = np.cumsum((moment + cross(p_c, force))[:, ::-1], axis=1)[:, ::-1] - cross(o[:-1], f)
    tau_dh = np.where(dh['revolute'], np.sum(mu * z, axis=2), np.sum(f * z, axis=2))
    return tau_dh @ dh['G']


def _rows(x):
    return np.asarray(x, dtype=float).reshape(1, 3)


def inverse_dynamics(model, q, qd, qdd):
    """Return tau (3,) in N m, N m, N that produces qdd (3,) at state (q, qd), with gravity."""
    g = model.gravity.reshape(1, 3)
    return newton_euler(model, q, _rows(qd), _rows(qdd), g)[0]


def mass_matrix(model, q):
    """Return B(q) (3, 3): columns of Newton-Euler with unit qdd, zero qd, zero gravity."""
    zero = np.zeros((3, 3))
    return newton_euler(model, q, zero, np.eye(3), zero).T


def velocity_torques(model, q, qd):
    """Return C(q, qd) qd (3,): Newton-Euler with the rates, zero qdd and zero gravity."""
    zero = np.zeros((1, 3))
    return newton_euler(model, q, _rows(qd), zero, zero)[0]


def gravity_torques(model, q):
    """Return g(q) (3,): Newton-Euler at rest with gravity only."""
    zero = np.zeros((1, 3))
    return newton_euler(model, q, zero, zero, model.gravity.reshape(1, 3))[0]


def nonlinear_torques(model, q, qd):
    """Return n(q, qd) = C(q, qd) qd + g(q) (3,): Newton-Euler at zero qdd."""
    return newton_euler(model, q, _rows(qd), np.zeros((1, 3)), model.gravity.reshape(1, 3))[0]


_FD_QD = np.zeros((4, 3))
_FD_QDD = np.vstack((np.zeros((1, 3)), np.eye(3)))


def mass_matrix_and_bias(model, q, qd):
    """Return (B (3, 3), n (3,)) from one batched Newton-Euler call."""
    qd_rows = _FD_QD.copy()
    qd_rows[0] = qd
    grav = np.zeros((4, 3))
    grav[0] = model.gravity
    tau = newton_euler(model, q, qd_rows, _FD_QDD, grav)
    return tau[1:].T, tau[0]


def forward_dynamics(model, q, qd, tau):
    """Return qdd (3,) solving B(q) qdd = tau - n(q, qd); tau (3,) in N m, N m, N."""
    B, n = mass_matrix_and_bias(model, q, qd)
    return solve_spd3(B, np.asarray(tau, dtype=float) - n)


def solve_spd3(B, rhs):
    """Solve B x = rhs for a symmetric positive definite 3x3 B by Cholesky (no inverse)."""
    b00, b10, b11 = B[0, 0], B[1, 0], B[1, 1]
    b20, b21, b22 = B[2, 0], B[2, 1], B[2, 2]
    l00 = b00 ** 0.5
    l10 = b10 / l00
    l20 = b20 / l00
    l11 = (b11 - l10 * l10) ** 0.5
    l21 = (b21 - l20 * l10) / l11
    l22 = (b22 - l20 * l20 - l21 * l21) ** 0.5
    y0 = rhs[0] / l00
    y1 = (rhs[1] - l10 * y0) / l11
    y2 = (rhs[2] - l20 * y0 - l21 * y1) / l22
    x2 = y2 / l22
    x1 = (y1 - l21 * x2) / l11
    x0 = (y0 - l10 * x1 - l20 * x2) / l00
    return np.array([x0, x1, x2])


def kinetic_energy(model, q, qd):
    """Return the kinetic energy 0.5 qd^T B(q) qd in J."""
    qd = np.asarray(qd, dtype=float)
    return 0.5 * float(qd @ mass_matrix(model, q) @ qd)


def potential_energy(model, q):
    """Return the gravitational potential energy -sum m_i g . p_ci in J (zero at the base)."""
    dh = model.dh
    R, o = frames(model, q)
    p_c = o[1:] + np.einsum('ijk,ik->ij', R, dh['coms'])
    return -float(np.sum(dh['masses'] * (p_c @ model.gravity)))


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


def worst_case_inertia(model, q3_nominal=None, grid=9, refine=40):
    """Return B_max,ii = max of B_ii(q) over the joint-limit box, and where it is reached.

    Unbounded joints are treated as follows: a revolute joint is searched over one turn;
    an unbounded insertion is fixed at q3_nominal (default model.q3_nominal, the seed's
    0.5 m).  Passing q3_nominal also fixes a bounded insertion at that value (the seed's
    procedure).  The search is a grid of `grid` points per joint followed by a shrinking
    coordinate search (`refine` rounds) from the best grid point of each B_ii.
    """
    lo = np.array(model.q_min, dtype=float)
    hi = np.array(model.q_max, dtype=float)
    for i in range(2):
        if not np.isfinite(lo[i]) or not np.isfinite(hi[i]) or hi[i] - lo[i] > 2 * np.pi:
            mid = 0.0 if not (np.isfinite(lo[i]) and np.isfinite(hi[i])) else 0.5 * (lo[i] + hi[i])
            lo[i], hi[i] = mid - np.pi, mid + np.pi
    fixed_q3 = q3_nominal
    if fixed_q3 is None and not (np.isfinite(lo[2]) and np.isfinite(hi[2])):
        fixed_q3 = model.q3_nominal
    if fixed_q3 is not None:
        lo[2] = hi[2] = float(fixed_q3)

    axes = [np.linspace(lo[i], hi[i], grid) if hi[i] > lo[i] else np.array([lo[i]])
            for i in range(3)]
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
