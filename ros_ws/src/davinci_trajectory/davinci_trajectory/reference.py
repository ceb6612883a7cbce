"""
Joint-space references q_d(t), qd_d(t), qdd_d(t) for the suture path and for steps.

Suture (seed §5): s(t) from a time law, p_d = p_alpha + R_alpha r(s),
p_dot_d = R_alpha r'(s) s_dot, p_ddot_d = R_alpha (r''(s) s_dot^2 + r'(s) s_ddot); then
q_d by inverse kinematics, qd_d = J^-1 p_dot_d and qdd_d = J^-1 (p_ddot_d - J_dot qd_d).
Step (seed §3.1 and §4.1): q_d = a constant target for t >= 0, qd_d = qdd_d = 0.

Every reference is a pure function of t: the yaw branch is chosen from a continuous
unwrap precomputed once along the path, so sample(t) returns the same bits for the same t
whatever was sampled before.  Pure numpy; no ROS.
"""

from dataclasses import dataclass, field, fields, replace
import math
from pathlib import Path

from davinci_dynamics import kinematics
from davinci_dynamics.resources import config_dir, names_a_file
import numpy as np
import yaml

from .path import CORNER_ANGLE_RAD, PathError, PlacedPath, SuturePath
from .time_law import make_time_law, time_at, TIME_LAWS, TimeLawError

KINDS = ('suture', 'step')
PATH_PRESETS = ('default', 'seed')
_PATH_KEYS = ('L', 'rho', 'R_alpha', 'p_alpha')


class ConfigError(ValueError):
    """An invalid reference configuration; the message names the key."""


def path_dir():
    """Return the directory holding the path preset files (installed share or source)."""
    return config_dir('davinci_trajectory', 'paths', __file__)


def load_path_file(source):
    """
    Return the path geometry dict (name, L, rho, R_alpha, p_alpha, source) of a preset/file.

    source is a preset name ('default', 'seed') or a path to a YAML file with the keys
    L (m), rho (m), R_alpha (3x3), p_alpha (3, m) and optionally name.
    """
    source = str(source)
    if names_a_file(source):
        path = Path(source)
    elif source in PATH_PRESETS:
        path = path_dir() / f'{source}.yaml'
    else:
        raise ConfigError(f'path_preset: unknown path preset {source!r}; choose one of '
                          f'{", ".join(PATH_PRESETS)} or give path_file')
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read path file ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML: {exc}') from None
    if not isinstance(data, dict):
        raise ConfigError(f'{path}: the file must hold a mapping at the top level')
    out = {'name': str(data.get('name', path.stem)), 'source': str(path)}
    for key in _PATH_KEYS:
        if key not in data:
            raise ConfigError(f'{path}: {key}: missing key')
        out[key] = data[key]
    unknown = sorted(set(data) - set(_PATH_KEYS) - {'name'})
    if unknown:
        raise ConfigError(f'{path}: unknown key(s) {", ".join(unknown)}; expected '
                          f'{", ".join(_PATH_KEYS)} and optionally name')
    return out


def _number(key, value, positive=False, allow_none=False):
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not math.isfinite(value):
        raise ConfigError(f'{key}: must be a finite number, got {value!r}')
    if positive and value <= 0.0:
        raise ConfigError(f'{key}: must be positive, got {value!r}')
    return float(value)


def _matrix(key, value, shape, allow_none=False):
    if value is None and allow_none:
        return None
    try:
        arr = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(f'{key}: must be numbers of shape {shape}, got {value!r}') from None
    if arr.shape != shape or not np.all(np.isfinite(arr)) \
            or any(isinstance(v, bool) for v in np.array(value, dtype=object).ravel()):
        raise ConfigError(f'{key}: must be finite numbers of shape {shape}, got {value!r}')
    return tuple(map(tuple, arr.tolist())) if len(shape) == 2 else tuple(arr.tolist())


@dataclass(frozen=True)
class ReferenceConfig:
    """
    Configuration of a reference (SI units; None path fields come from the preset/file).

    kind: 'suture' | 'step'; path_preset: 'default' | 'seed'; path_file: a YAML path file
    (overrides path_preset when not empty); L, rho (m), R_alpha (3x3), p_alpha (3, m):
    overrides of the path file; time_law: 'cubic' | 'rest_at_corners'; t_f (s): duration;
    step_target (3,): q_d of a step (rad, rad, m); min_insertion_m, min_cos_pitch:
    singularity margins of the pre-flight; corner_angle_rad: tangent turn that makes a
    corner; preflight_samples: samples of the pre-flight; check_velocity: compare qd_d
    with the model's velocity limits.
    """

    kind: str = 'suture'
    path_preset: str = 'default'
    path_file: str = ''
    L: float = None
    rho: float = None
    R_alpha: tuple = None
    p_alpha: tuple = None
    time_law: str = 'cubic'
    t_f: float = 10.0
    step_target: tuple = (0.5, 0.5, 0.12)
    min_insertion_m: float = 0.02
    min_cos_pitch: float = 0.1
    corner_angle_rad: float = CORNER_ANGLE_RAD
    preflight_samples: int = 4001
    check_velocity: bool = True

    def __post_init__(self):
        """Validate every field; raise ConfigError naming the key."""
        if self.kind not in KINDS:
            raise ConfigError(f'kind: must be one of {", ".join(KINDS)}, got {self.kind!r}')
        if self.time_law not in TIME_LAWS:
            raise ConfigError(f'time_law: must be one of {", ".join(TIME_LAWS)}, '
                              f'got {self.time_law!r}')
        if not isinstance(self.path_preset, str) or not isinstance(self.path_file, str):
            raise ConfigError('path_preset, path_file: must be strings')
        if not self.path_file and self.path_preset not in PATH_PRESETS:
            raise ConfigError(f'path_preset: must be one of {", ".join(PATH_PRESETS)} '
                              f'(or set path_file), got {self.path_preset!r}')
        sets = object.__setattr__
        sets(self, 'L', _number('L', self.L, positive=True, allow_none=True))
        sets(self, 'rho', _number('rho', self.rho, positive=True, allow_none=True))
        sets(self, 'R_alpha', _matrix('R_alpha', self.R_alpha, (3, 3), allow_none=True))
        sets(self, 'p_alpha', _matrix('p_alpha', self.p_alpha, (3,), allow_none=True))
        sets(self, 't_f', _number('t_f', self.t_f, positive=True))
        sets(self, 'step_target', _matrix('step_target', self.step_target, (3,)))
        sets(self, 'min_insertion_m', _number('min_insertion_m', self.min_insertion_m))
        sets(self, 'min_cos_pitch', _number('min_cos_pitch', self.min_cos_pitch))
        sets(self, 'corner_angle_rad',
             _number('corner_angle_rad', self.corner_angle_rad, positive=True))
        if self.min_insertion_m < 0.0:
            raise ConfigError(f'min_insertion_m: must be >= 0, got {self.min_insertion_m}')
        if not 0.0 <= self.min_cos_pitch < 1.0:
            raise ConfigError(f'min_cos_pitch: must be in [0, 1), got {self.min_cos_pitch}')
        if isinstance(self.preflight_samples, bool) \
                or not isinstance(self.preflight_samples, int) or self.preflight_samples < 2:
            raise ConfigError('preflight_samples: must be an integer >= 2, got '
                              f'{self.preflight_samples!r}')
        if not isinstance(self.check_velocity, bool):
            raise ConfigError(f'check_velocity: must be true or false, got '
                              f'{self.check_velocity!r}')

    @classmethod
    def from_dict(cls, data):
        """Build a config from a mapping of field names (unknown keys are an error)."""
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(f'reference config must be a mapping, got {type(data).__name__}')
        names = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(names))
        if unknown:
            raise ConfigError(f'{", ".join(unknown)}: unknown key(s); expected some of '
                              f'{", ".join(names)}')
        return cls(**data)

    def with_overrides(self, **changes):
        """Return a copy with some fields replaced (validated again)."""
        return replace(self, **changes)


def resolve_path(config):
    """Return the path geometry dict of config: preset/file values, then config overrides."""
    geometry = load_path_file(config.path_file or config.path_preset)
    for key in _PATH_KEYS:
        value = getattr(config, key)
        if value is not None:
            geometry[key] = value
    for key in ('L', 'rho'):
        geometry[key] = _number(f'{geometry["source"]}: {key}', geometry[key], positive=True)
    geometry['R_alpha'] = np.array(
        _matrix(f'{geometry["source"]}: R_alpha', geometry['R_alpha'], (3, 3)))
    geometry['p_alpha'] = np.array(
        _matrix(f'{geometry["source"]}: p_alpha', geometry['p_alpha'], (3,)))
    return geometry


def _unbounded(model):
    """Return model with infinite position limits: IK gives the geometry, pre-flight judges."""
    inf = np.full(3, np.inf)
    return replace(model, q_min=-inf, q_max=inf)


def _initial_yaw_near(model, raw_yaw):
    """Return the yaw on the 2 pi branch of raw_yaw inside the yaw limits, nearest their middle."""
    lo, hi = float(model.q_min[0]), float(model.q_max[0])
    if lo <= raw_yaw <= hi:
        return raw_yaw
    mid = 0.5 * (lo + hi) if math.isfinite(lo + hi) else 0.0
    return raw_yaw + 2.0 * math.pi * round((mid - raw_yaw) / (2.0 * math.pi))


class StepReference:
    """Constant q_d = target for t >= 0 with zero velocity and acceleration (seed §3.1, §4.1)."""

    kind = 'step'

    def __init__(self, model, target, duration):
        self.model = model
        self.joint_names = tuple(model.joint_names)
        self.target = np.array(target, dtype=float).reshape(3)
        self.target.setflags(write=False)
        self.duration = float(duration)
        self.name = 'step'
        self.path = None
        self.placed = None
        self.time_law = None
        self.corners = ()

    def sample(self, t):
        """Return (q_d, qd_d, qdd_d) each (3,) at time t (s)."""
        return self.target.copy(), np.zeros(3), np.zeros(3)

    def pose(self, t):
        """Return (p_d (3,) m, R_d (3, 3)): the tip pose of the target configuration."""
        return kinematics.tip_pose(self.model, self.target)

    def twist(self, t):
        """Return (p_dot_d (3,) m/s, omega_d (3,) rad/s): zero for a step."""
        return np.zeros(3), np.zeros(3)

    def describe(self):
        """Return a one-line description."""
        return (f'step reference to q_d = {self.target.tolist()} (rad, rad, m) over '
                f'{self.duration:g} s')


@dataclass
class _YawUnwrap:
    s: np.ndarray = field(default_factory=lambda: np.zeros(0))
    yaw: np.ndarray = field(default_factory=lambda: np.zeros(0))


class SutureReference:
    """Joint references along a placed suture path timed by a time law."""

    kind = 'suture'

    def __init__(self, model, placed, time_law, corners=(), name='suture', unwrap_samples=4001):
        self.model = model
        self.joint_names = tuple(model.joint_names)
        self.placed = placed
        self.path = placed.path
        self.time_law = time_law
        self.corners = tuple(corners)
        self.name = name
        self.duration = time_law.duration
        self._ik_model = _unbounded(model)
        self._unwrap = self._build_unwrap(unwrap_samples)

    def _build_unwrap(self, n):
        """Follow the path once with q_near = previous q and keep the continuous yaw."""
        s_grid = self.path.sample_s(n)
        keep_s, keep_yaw = [], []
        q_prev = None
        for s in s_grid:
            try:
                q = kinematics.inverse_kinematics(self._ik_model, self.placed.position(s),
                                                  q_near=q_prev)
            except kinematics.UnreachableError:
                continue
            if q_prev is None:
                q[0] = _initial_yaw_near(self.model, q[0])
            q_prev = q
            keep_s.append(s)
            keep_yaw.append(q[0])
        return _YawUnwrap(np.array(keep_s), np.array(keep_yaw))

    def _yaw_guess(self, s):
        if self._unwrap.s.size == 0:
            return 0.0
        return float(np.interp(s, self._unwrap.s, self._unwrap.yaw))

    def configuration(self, s):
        """
        Return q (3,) placing the tip at p(s); raises kinematics.UnreachableError if singular.

        Joint limits are not enforced here (the pre-flight check does that).
        """
        p = self.placed.position(s)
        return kinematics.inverse_kinematics(self._ik_model, p,
                                             q_near=(self._yaw_guess(s), 0.0, 0.0))

    def sample(self, t):
        """Return (q_d, qd_d, qdd_d) each (3,) in (rad, rad, m) and rates at time t (s)."""
        s, sd, sdd = self.time_law.evaluate(t)
        p, dp, ddp = self.placed.derivatives(s)
        q = kinematics.inverse_kinematics(self._ik_model, p,
                                          q_near=(self._yaw_guess(s), 0.0, 0.0))
        J = kinematics.tip_jacobian(self.model, q)
        p_dot = dp * sd
        p_ddot = ddp * (sd * sd) + dp * sdd
        qd = np.linalg.solve(J, p_dot)
        qdd = np.linalg.solve(J, p_ddot - kinematics.tip_jacobian_dot_qd(self.model, q, qd))
        return q, qd, qdd

    def path_state(self, t):
        """Return (s m, s_dot m/s, s_ddot m/s^2) of the time law at t (s)."""
        return self.time_law.evaluate(t)

    def pose(self, t):
        """Return (p_d (3,) m, R_d (3, 3)) = (p_alpha + R_alpha r(s), R_alpha R^alpha(s))."""
        s = self.time_law.evaluate(t)[0]
        R, _ = self.placed.orientation(s)
        return self.placed.position(s), R

    def twist(self, t):
        """Return (p_dot_d (3,) m/s, omega_d (3,) rad/s) at t (s) (seed eqs. 55-56)."""
        s, sd, _ = self.time_law.evaluate(t)
        _, dp, _ = self.placed.derivatives(s)
        return dp * sd, self.placed.angular_rate(s) * sd

    def time_of(self, s):
        """Return the time (s) at which the time law reaches arc length s (m)."""
        return time_at(self.time_law, s)

    def describe(self):
        """Return a one-line description."""
        return (f'suture path {self.name!r}: L = {self.path.L:g} m, rho = {self.path.rho:g} m, '
                f'length {self.path.length:.6g} m, {len(self.corners)} corners, '
                f'time law {self.time_law.name} over {self.duration:g} s')


def build_reference(model, config):
    """
    Return the Reference (SutureReference | StepReference) that config describes.

    Raises ConfigError (bad keys or files) or a ValueError of the path/time law.
    """
    if isinstance(config, dict):
        config = ReferenceConfig.from_dict(config)
    if config.kind == 'step':
        return StepReference(model, config.step_target, config.t_f)
    geometry = resolve_path(config)
    try:
        path = SuturePath(geometry['L'], geometry['rho'])
        placed = PlacedPath(path, geometry['R_alpha'], geometry['p_alpha'])
        corners = path.corners(config.corner_angle_rad)
        law = make_time_law(config.time_law, path.length, config.t_f, [c.s for c in corners])
    except (PathError, TimeLawError) as exc:
        raise ConfigError(f'{geometry["source"]}: {exc}') from None
    return SutureReference(model, placed, law, corners, name=geometry['name'],
                           unwrap_samples=max(config.preflight_samples, 2001))
