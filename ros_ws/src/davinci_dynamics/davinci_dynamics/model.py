"""
Load and validate the arm model: one YAML file in SI units, one frozen dataclass.

The model holds everything the algorithms need: DH geometry constants (e, b, sigma,
gamma), the five links' inertial parameters, gravity, joint names and limits.  It is
validated once here; every algorithm downstream trusts it.
"""

from dataclasses import dataclass, field, replace
import math
from pathlib import Path

import numpy as np
import yaml

from .resources import config_dir, names_a_file

PRESETS = ('default', 'seed')
N_JOINTS = 3
N_LINKS = 5


class ModelError(ValueError):
    """A model file that cannot be used; the message names the file, key and link."""


@dataclass(frozen=True)
class Link:
    """
    Inertial parameters of one link, expressed in its DH frame i.

    mass in kg; com (3,) in m from the frame-i origin; inertia (3, 3) in kg m^2 about the
    COM with the axes of frame i.
    """

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class ArmModel:
    """The da Vinci Xi arm reduced to three actuated joints (yaw, pitch, insertion)."""

    name: str
    joint_names: tuple
    e: float
    b: float
    sigma: float
    gamma: float
    links: tuple
    gravity: np.ndarray
    q_min: np.ndarray
    q_max: np.ndarray
    qd_max: np.ndarray
    tau_max: np.ndarray
    q3_nominal: float
    source: str = ''
    mass_scale: float = 1.0
    # Derived from the fields above in __post_init__ (see _derive): DH constants, G, arrays.
    dh: dict = field(init=False, compare=False, repr=False)

    def __post_init__(self):
        """Derive the constant DH arrays once; replace() re-derives them."""
        object.__setattr__(self, 'dh', _derive(self))

    def scaled(self, mass_scale):
        """Return this model with every mass and inertia multiplied by mass_scale (> 0)."""
        if not (math.isfinite(mass_scale) and mass_scale > 0.0):
            raise ModelError(f'mass_scale must be a positive number, got {mass_scale!r}')
        links = tuple(
            replace(lk, mass=lk.mass * mass_scale, inertia=_frozen(lk.inertia * mass_scale))
            for lk in self.links)
        return replace(self, links=links, mass_scale=self.mass_scale * mass_scale,
                       name=f'{self.name}*{mass_scale:g}')

    def with_gravity(self, gravity):
        """Return this model with another gravity vector (3,) in m/s^2 (base frame)."""
        return replace(self, gravity=_frozen(np.asarray(gravity, dtype=float).reshape(3)))

    def summary(self):
        """Return a multi-line human-readable description of the model."""
        lines = [f'model {self.name!r} from {self.source or "<memory>"}',
                 f'  geometry: e = {self.e:.4f} m, b = {self.b:.4f} m, '
                 f'sigma = {self.sigma:.4f} rad, gamma = {self.gamma:.4f} rad',
                 f'  gravity: {np.array2string(self.gravity, precision=3)} m/s^2']
        for lk in self.links:
            lines.append(f'  {lk.name}: m = {lk.mass:g} kg, com = {np.array2string(lk.com)} m, '
                         f'I = diag{tuple(float(x) for x in np.diag(lk.inertia))} kg m^2')
        for i, jn in enumerate(self.joint_names):
            lines.append(f'  joint {jn}: q in [{self.q_min[i]:g}, {self.q_max[i]:g}], '
                         f'|qd| <= {self.qd_max[i]:g}, |tau| <= {self.tau_max[i]:g}')
        return '\n'.join(lines)


def model_dir():
    """Return the directory holding the preset model files (installed share or source)."""
    return config_dir('davinci_dynamics', 'models', __file__)


def model_path(preset):
    """Return the path of a preset model file ('default' or 'seed')."""
    if preset not in PRESETS:
        raise ModelError(f'unknown model preset {preset!r}; choose one of {", ".join(PRESETS)}'
                         ' or give a path to a YAML model file')
    return model_dir() / f'{preset}.yaml'


def load_model(source='default'):
    """
    Load and validate a model from a preset name or a YAML file path.

    Raises ModelError naming the file, the key and the link on any invalid input.
    """
    source = str(source)
    path = Path(source) if names_a_file(source) else model_path(source)
    try:
        text = path.read_text()
    except OSError as exc:
        raise ModelError(f'{path}: cannot read model file ({exc.strerror})') from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ModelError(f'{path}: not valid YAML: {exc}') from None
    return model_from_dict(data, source=str(path))


def model_from_dict(data, source='<dict>'):
    """Build and validate an ArmModel from the parsed YAML structure."""
    where = _Where(source)
    if not isinstance(data, dict):
        raise where.error('', 'the file must hold a mapping at the top level')
    geometry = where.mapping(data, 'geometry')
    e = where.positive(geometry, 'e', 'geometry.')
    b = where.positive(geometry, 'b', 'geometry.')
    sigma = where.number(geometry, 'sigma', 'geometry.')
    gamma = where.number(geometry, 'gamma', 'geometry.')

    links_data = where.get(data, 'links')
    if not isinstance(links_data, list) or len(links_data) != N_LINKS:
        raise where.error('links', f'must be a list of {N_LINKS} links')
    links = tuple(_load_link(where, i, lk) for i, lk in enumerate(links_data))

    names = where.get(data, 'joint_names')
    if (not isinstance(names, list) or len(names) != N_JOINTS
            or not all(isinstance(n, str) and n for n in names) or len(set(names)) != N_JOINTS):
        raise where.error('joint_names', f'must be a list of {N_JOINTS} distinct non-empty names')

    gravity = where.vector(data, 'gravity', 3)
    limits = where.mapping(data, 'limits')
    q_min = where.vector(limits, 'position_min', N_JOINTS, 'limits.', allow_inf=True)
    q_max = where.vector(limits, 'position_max', N_JOINTS, 'limits.', allow_inf=True)
    for i in range(N_JOINTS):
        if not q_min[i] < q_max[i]:
            raise where.error('limits.position_min',
                              f'joint {names[i]}: lower limit {q_min[i]} is not below the '
                              f'upper limit {q_max[i]}')
    qd_max = where.vector(limits, 'velocity_max', N_JOINTS, 'limits.', allow_inf=True)
    tau_max = where.vector(limits, 'effort_max', N_JOINTS, 'limits.', allow_inf=True)
    for key, vec in (('velocity_max', qd_max), ('effort_max', tau_max)):
        if np.any(vec <= 0.0):
            raise where.error(f'limits.{key}', 'every entry must be positive')
    q3_nominal = where.positive(data, 'q3_nominal')

    model = ArmModel(
        name=str(data.get('name', Path(source).stem)), joint_names=tuple(names),
        e=e, b=b, sigma=sigma, gamma=gamma, links=links, gravity=_frozen(gravity),
        q_min=_frozen(q_min), q_max=_frozen(q_max), qd_max=_frozen(qd_max),
        tau_max=_frozen(tau_max), q3_nominal=q3_nominal, source=source)
    return model


def _load_link(where, i, data):
    label = f'links[{i}]'
    if not isinstance(data, dict):
        raise where.error(label, 'must be a mapping with name, mass, com, inertia')
    name = data.get('name', f'link{i + 1}')
    label = f'links[{i}] ({name})'
    mass = where.positive(data, 'mass', label + '.')
    com = where.vector(data, 'com', 3, label + '.')
    inertia = data.get('inertia')
    if inertia is None:
        raise where.error(label + '.inertia', 'missing key')
    try:
        inertia = np.array(inertia, dtype=float)
    except (TypeError, ValueError):
        raise where.error(label + '.inertia', 'must be a 3x3 matrix of numbers') from None
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise where.error(label + '.inertia',
                          f'must be a 3x3 matrix of finite numbers, got shape {inertia.shape}')
    check_inertia(inertia, f'{where.source}: {label}.inertia')
    return Link(name=str(name), mass=mass, com=_frozen(com), inertia=_frozen(inertia))


def check_inertia(inertia, label):
    """Raise ModelError unless inertia (3, 3) is symmetric positive definite and physical."""
    inertia = np.asarray(inertia, dtype=float)
    scale = max(float(np.max(np.abs(inertia))), 1e-300)
    if np.max(np.abs(inertia - inertia.T)) > 1e-12 * scale:
        raise ModelError(f'{label}: inertia tensor is not symmetric')
    eig = np.linalg.eigvalsh(inertia)
    if eig[0] <= 0.0:
        raise ModelError(f'{label}: inertia tensor is not positive definite '
                         f'(principal moments {eig.tolist()})')
    tol = 1e-12 * scale
    for k in range(3):
        others = eig[(k + 1) % 3] + eig[(k + 2) % 3]
        if eig[k] > others + tol:
            raise ModelError(f'{label}: principal moments {eig.tolist()} break the triangle '
                             f'inequality ({eig[k]:g} > {others:g}): no rigid body has them')


def _derive(model):
    """
    Precompute the constant DH data of the 5-link chain (design §3, seed Table 4).

    theta_i = G_theta q + theta0, d_i = G_d q + d0 per DH row; G (5, 3) maps actuated rates
    to DH joint rates (rows e1, e2, -e2, e2, e3).
    """
    e, b, sg, gm = model.e, model.b, model.sigma, model.gamma
    theta0 = np.array([math.pi, math.pi + gm, -gm + sg - math.pi / 2, -sg, 0.0])
    d0 = np.array([-e * math.cos(sg), 0.0, 0.0, 0.0, b * math.cos(gm)])
    a = np.array([e * math.sin(sg), b, e, b * math.sin(gm), 0.0])
    alpha = np.array([math.pi / 2, 0.0, 0.0, math.pi / 2, 0.0])
    coupling = np.array([[1.0, 0.0, 0.0],
                         [0.0, 1.0, 0.0],
                         [0.0, -1.0, 0.0],
                         [0.0, 1.0, 0.0],
                         [0.0, 0.0, 1.0]])
    revolute = np.array([True, True, True, True, False])
    masses = np.array([lk.mass for lk in model.links])
    coms = np.array([lk.com for lk in model.links])
    inertias = np.array([lk.inertia for lk in model.links])
    arrays = {'theta0': theta0, 'd0': d0, 'a': a, 'alpha': alpha, 'G': coupling,
              'revolute': revolute, 'cos_alpha': np.cos(alpha), 'sin_alpha': np.sin(alpha),
              'masses': masses, 'coms': coms, 'inertias': inertias}
    return {key: _frozen(val) for key, val in arrays.items()}


def _frozen(array):
    array = np.array(array, copy=True)
    array.setflags(write=False)
    return array


class _Where:
    """Helpers that read keys and raise ModelError naming the file and key."""

    def __init__(self, source):
        self.source = source

    def error(self, key, message):
        return ModelError(f'{self.source}: {key}: {message}' if key else
                          f'{self.source}: {message}')

    def get(self, data, key, prefix=''):
        if not isinstance(data, dict) or key not in data:
            raise self.error(prefix + key, 'missing key')
        return data[key]

    def mapping(self, data, key, prefix=''):
        value = self.get(data, key, prefix)
        if not isinstance(value, dict):
            raise self.error(prefix + key, 'must be a mapping')
        return value

    def number(self, data, key, prefix=''):
        value = self.get(data, key, prefix)
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value):
            raise self.error(prefix + key, f'must be a finite number, got {value!r}')
        return float(value)

    def positive(self, data, key, prefix=''):
        value = self.number(data, key, prefix)
        if value <= 0.0:
            raise self.error(prefix + key, f'must be positive, got {value!r}')
        return value

    def vector(self, data, key, size, prefix='', allow_inf=False):
        value = self.get(data, key, prefix)
        if (not isinstance(value, list) or len(value) != size
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                           for v in value)):
            raise self.error(prefix + key, f'must be a list of {size} numbers, got {value!r}')
        vec = np.array(value, dtype=float)
        if np.any(np.isnan(vec)) or (not allow_inf and not np.all(np.isfinite(vec))):
            raise self.error(prefix + key, f'entries must be finite numbers, got {value!r}')
        return vec
