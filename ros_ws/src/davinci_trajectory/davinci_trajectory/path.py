"""
The suture path of seed §5: six sub-paths in the path frame alpha, and their placement.

Sub-paths (seed eqs. 43-52), with D = sqrt(L^2 + 4 rho^2) and theta = u / rho for the
local arc length u of each sub-path:

1. line        r = (0, u, rho),                                   0 <= u <= L
2. semicircle  r = (rho (1 - cos theta), L, rho (1 - sin theta)),  0 <= u <= pi rho
3. line        r = (2 rho (1 - u / D), L (1 + u / D), rho),         0 <= u <= D
4. semicircle  r = (rho (1 - cos theta), 2 L, rho (1 - sin theta)), 0 <= u <= pi rho
5. line        r = (2 rho (1 - u / D), L (2 + u / D), rho),         0 <= u <= D
6. semicircle  r = (rho (1 - cos theta), 3 L, rho (1 - sin theta)), 0 <= u <= pi rho

Orientations: R1 = R5 = I, R3 = diag(-1, 1, -1) = Ry(-pi), R2 = R6 = Ry(-theta) (seed
eqs. 47-51).  The seed's R4 (eq. 50) is not a rotation (det = cos 2 theta); it is taken
here as Ry(-pi - theta), the only rotation that keeps the seed's diagonal, joins R3 and
R5 continuously and, like R2 and R6, keeps the tangent fixed in the tool frame (the frame
turns with the needle at -1/rho rad per metre about y).  Derivatives with respect to s
are derived from these formulas (the seed's tables, eqs. 57-58, contain typos).

Placement (seed eqs. 53-54): p(s) = p_alpha + R_alpha r(s), R(s) = R_alpha R^alpha(s).
All lengths in metres.  Pure numpy; no ROS.
"""

import bisect
from dataclasses import dataclass
import math

import numpy as np

#: Default threshold (rad) on the angle between outgoing and incoming unit tangents
#: above which a junction counts as a corner.
CORNER_ANGLE_RAD = math.radians(1.0)


class PathError(ValueError):
    """Invalid path parameters or placement."""


def rot_y(angle):
    """Return the rotation (3, 3) about y by angle (rad)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_y_derivative(angle):
    """Return d Ry(angle) / d angle (3, 3)."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[-s, 0.0, c], [0.0, 0.0, 0.0], [-c, 0.0, -s]])


def vee(skew):
    """Return the vector (3,) of a skew-symmetric matrix (3, 3) (its antisymmetric part)."""
    return 0.5 * np.array([skew[2, 1] - skew[1, 2], skew[0, 2] - skew[2, 0],
                           skew[1, 0] - skew[0, 1]])


@dataclass(frozen=True)
class PathPoint:
    """
    Everything known about the path at one s (path frame alpha, metres).

    r, dr, ddr (3,): position, dr/ds (unit tangent), d2r/ds2 (1/m); R, dR (3, 3):
    orientation and dR/ds (1/m); index: 0-based sub-path; u: local arc length (m).
    """

    r: np.ndarray
    dr: np.ndarray
    ddr: np.ndarray
    R: np.ndarray
    dR: np.ndarray
    index: int
    u: float


class _Line:
    """Straight sub-path from start to end with a constant orientation."""

    kind = 'line'

    def __init__(self, start, end, rotation):
        self.start = np.asarray(start, dtype=float)
        delta = np.asarray(end, dtype=float) - self.start
        self.length = float(np.linalg.norm(delta))
        self.direction = delta / self.length
        self.rotation = np.asarray(rotation, dtype=float)

    def evaluate(self, u):
        """Return (r, dr, ddr, R, dR) at local arc length u."""
        zero3 = np.zeros(3)
        return (self.start + u * self.direction, self.direction.copy(), zero3,
                self.rotation.copy(), np.zeros((3, 3)))


class _Arc:
    """Semicircle r = (rho (1 - cos th), y, rho (1 - sin th)), R = Ry(phase - th)."""

    kind = 'semicircle'

    def __init__(self, rho, y, phase):
        self.rho = float(rho)
        self.y = float(y)
        self.phase = float(phase)
        self.length = math.pi * self.rho

    def evaluate(self, u):
        """Return (r, dr, ddr, R, dR) at local arc length u."""
        rho = self.rho
        th = u / rho
        c, s = math.cos(th), math.sin(th)
        r = np.array([rho * (1.0 - c), self.y, rho * (1.0 - s)])
        dr = np.array([s, 0.0, -c])
        ddr = np.array([c, 0.0, s]) / rho
        angle = self.phase - th
        return r, dr, ddr, rot_y(angle), -rot_y_derivative(angle) / rho


@dataclass(frozen=True)
class SubPath:
    """One sub-path: 0-based index, kind ('line' | 'semicircle'), global s range (m)."""

    index: int
    kind: str
    s_start: float
    s_end: float

    @property
    def length(self):
        """Return the arc length in m."""
        return self.s_end - self.s_start

    @property
    def label(self):
        """Return a human-readable name, 1-based as in the seed: 'sub-path 2 (semicircle)'."""
        return f'sub-path {self.index + 1} ({self.kind})'


@dataclass(frozen=True)
class Corner:
    """A tangent corner at the junction after sub-path `index` (0-based), at global s (m)."""

    index: int
    s: float
    angle: float


class SuturePath:
    """
    The six-sub-path suture of seed eqs. 43-52 in its own frame alpha.

    Parameters: L (m) the stitch spacing along y, rho (m) the semicircle radius.
    """

    def __init__(self, L, rho):
        for name, value in (('L', L), ('rho', rho)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value) or value <= 0.0:
                raise PathError(f'path parameter {name} must be a positive number (m), '
                                f'got {value!r}')
        self.L = float(L)
        self.rho = float(rho)
        L, rho = self.L, self.rho
        eye = np.eye(3)
        flip = np.diag([-1.0, 1.0, -1.0])
        self._segments = (
            _Line((0.0, 0.0, rho), (0.0, L, rho), eye),
            _Arc(rho, L, 0.0),
            _Line((2.0 * rho, L, rho), (0.0, 2.0 * L, rho), flip),
            _Arc(rho, 2.0 * L, -math.pi),
            _Line((2.0 * rho, 2.0 * L, rho), (0.0, 3.0 * L, rho), eye),
            _Arc(rho, 3.0 * L, 0.0),
        )
        starts = [0.0]
        for seg in self._segments:
            starts.append(starts[-1] + seg.length)
        self._starts = tuple(starts)
        self.subpaths = tuple(
            SubPath(i, seg.kind, starts[i], starts[i + 1]) for i, seg in enumerate(self._segments))

    @property
    def length(self):
        """Return the total arc length in m: L + 3 pi rho + 2 sqrt(L^2 + 4 rho^2)."""
        return self._starts[-1]

    @property
    def junctions(self):
        """Return the global s (m) of the five junctions between sub-paths (5,)."""
        return np.array(self._starts[1:-1])

    def locate(self, s):
        """
        Return (index 0..5, local u in m) for a global s, clamped to [0, length].

        A junction belongs to the sub-path that starts there (the end of the path to the
        last sub-path).
        """
        s = min(max(float(s), 0.0), self.length)
        i = bisect.bisect_right(self._starts, s) - 1
        i = min(max(i, 0), len(self._segments) - 1)
        return i, min(s - self._starts[i], self._segments[i].length)

    def evaluate_local(self, index, u):
        """Return the PathPoint of sub-path index (0-based) at local arc length u (m)."""
        r, dr, ddr, R, dR = self._segments[index].evaluate(float(u))
        return PathPoint(r, dr, ddr, R, dR, index, float(u))

    def evaluate(self, s):
        """Return the PathPoint at global arc length s (m), clamped to the path."""
        return self.evaluate_local(*self.locate(s))

    def position(self, s):
        """Return r(s) (3,) in m, path frame."""
        return self.evaluate(s).r

    def corners(self, threshold_rad=CORNER_ANGLE_RAD):
        """
        Return the junctions whose tangent turns by more than threshold_rad (tuple of Corner).

        The angle is between the unit tangent leaving sub-path i at its end and the unit
        tangent entering sub-path i + 1 at its start, from the geometry above.
        """
        out = []
        for i in range(len(self._segments) - 1):
            t_out = self.evaluate_local(i, self._segments[i].length).dr
            t_in = self.evaluate_local(i + 1, 0.0).dr
            cos_angle = float(np.dot(t_out, t_in)
                              / (np.linalg.norm(t_out) * np.linalg.norm(t_in)))
            angle = math.acos(min(1.0, max(-1.0, cos_angle)))
            if angle > threshold_rad:
                out.append(Corner(i, self._starts[i + 1], angle))
        return tuple(out)

    def sample_s(self, n):
        """Return n >= 2 increasing s values (m) over the path, every junction included."""
        n = max(int(n), 2)
        grid = np.linspace(0.0, self.length, n)
        return np.unique(np.concatenate((grid, self.junctions)))


def check_rotation(R, name='R_alpha'):
    """Return R (3, 3) as float array; raise PathError unless it is a proper rotation."""
    try:
        R = np.array(R, dtype=float)
    except (TypeError, ValueError):
        raise PathError(f'{name} must be a 3x3 matrix of numbers, got {R!r}') from None
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise PathError(f'{name} must be a 3x3 matrix of finite numbers, got shape {R.shape}')
    if np.max(np.abs(R @ R.T - np.eye(3))) > 1e-9 or np.linalg.det(R) < 0.0:
        raise PathError(f'{name} must be a rotation matrix (orthonormal, det +1), got '
                        f'{R.tolist()}')
    return R


class PlacedPath:
    """A SuturePath placed in the base frame by R_alpha (3, 3) and p_alpha (3,) m."""

    def __init__(self, path, R_alpha, p_alpha):
        self.path = path
        self.R_alpha = check_rotation(R_alpha)
        self.R_alpha.setflags(write=False)
        p = np.array(p_alpha, dtype=float).reshape(-1)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise PathError(f'p_alpha must be 3 finite numbers (m), got {p_alpha!r}')
        self.p_alpha = p
        self.p_alpha.setflags(write=False)

    @property
    def length(self):
        """Return the total arc length in m."""
        return self.path.length

    def derivatives(self, s):
        """Return (p, dp/ds, d2p/ds2) each (3,) in the base frame at s (m)."""
        pt = self.path.evaluate(s)
        Ra = self.R_alpha
        return self.p_alpha + Ra @ pt.r, Ra @ pt.dr, Ra @ pt.ddr

    def position(self, s):
        """Return p(s) (3,) m in the base frame (seed eq. 54)."""
        return self.p_alpha + self.R_alpha @ self.path.evaluate(s).r

    def orientation(self, s):
        """Return (R, dR/ds) (3, 3) each in the base frame (seed eq. 53)."""
        pt = self.path.evaluate(s)
        return self.R_alpha @ pt.R, self.R_alpha @ pt.dR

    def angular_rate(self, s):
        """Return omega per unit s_dot (3,) rad/m: vect(R_a dR/ds R^T R_a^T) (seed eq. 56)."""
        pt = self.path.evaluate(s)
        return self.R_alpha @ vee(pt.dR @ pt.R.T)

    def sample_poses(self, n):
        """Return (s (m,), p (m, 3), R (m, 3, 3)) at about n samples, junctions included."""
        s = self.path.sample_s(n)
        p = np.empty((len(s), 3))
        R = np.empty((len(s), 3, 3))
        for k, sk in enumerate(s):
            pt = self.path.evaluate(sk)
            p[k] = self.p_alpha + self.R_alpha @ pt.r
            R[k] = self.R_alpha @ pt.R
        return s, p, R
