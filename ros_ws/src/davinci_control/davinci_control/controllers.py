"""
Configured controllers: gains, stability report and one compute() per sample (pure).

PdController and ComputedTorqueController wrap the laws of laws.py with their gains and
the margins of their sampled loops (stability.py).  The ROS nodes and an offline closed
loop use the same objects: compute(q, qd, q_d, qd_d, qdd_d) -> tau (3,).

ControllerConfig holds every controller parameter; parse_config() validates raw
parameter values (as a ROS node reads them) into one.
"""

from dataclasses import dataclass
import itertools
import math

from davinci_dynamics import dynamics
import numpy as np

from . import laws, stability

MODES = ('lockstep', 'realtime')
# Extra delay of the loop in whole periods: lockstep answers inside the period; in real
# time the answer to the state at t_k is applied from t_{k+1} on.
DELAY_STEPS = {'lockstep': 0, 'realtime': 1}


@dataclass(frozen=True)
class ControllerConfig:
    """Controller parameters, validated (units in the names; arrays are (3,) tuples)."""

    model: str = 'default'
    natural_frequency_hz: tuple = (50.0, 50.0, 50.0)
    damping_ratio: tuple = (1.0, 1.0, 1.0)
    control_period_s: float = 0.001
    mode: str = 'lockstep'
    min_phase_margin_deg: float = stability.DEFAULT_MIN_PHASE_MARGIN_DEG
    diagnostics_period_s: float = 1.0
    # decentralized PD only
    b_max: tuple = None
    q3_nominal_m: float = None
    # computed torque only
    mass_scale: float = 1.0

    @property
    def delay_steps(self):
        """Return the loop's extra delay in periods for this mode (0 or 1)."""
        return DELAY_STEPS[self.mode]


def _per_joint(value, name, n=3):
    if isinstance(value, (bool, str)) or value is None:
        raise ValueError(f'{name} must be one number or a list of {n}, got {value!r}')
    arr = np.atleast_1d(np.asarray(list(value) if not np.isscalar(value) else value,
                                   dtype=float))
    if arr.size == 1:
        arr = np.full(n, float(arr[0]))
    if arr.shape != (n,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise ValueError(f'{name} must be one positive number or a list of {n}, '
                         f'got {list(np.ravel(arr))}')
    return tuple(float(x) for x in arr)


def _positive(value, name):
    if isinstance(value, (bool, str)) or value is None:
        raise ValueError(f'{name} must be a positive number, got {value!r}')
    value = float(value)
    if not (math.isfinite(value) and value > 0.0):
        raise ValueError(f'{name} must be a positive number, got {value!r}')
    return value


def parse_config(values):
    """
    Return a ControllerConfig from a mapping of raw parameter values.

    Missing keys keep their defaults; None or an empty list for b_max / q3_nominal_m
    means "compute" / "use the model's q3_nominal".  Raises ValueError naming the
    parameter on any invalid value.
    """
    cfg = {}
    if 'model' in values:
        if not isinstance(values['model'], str) or not values['model']:
            raise ValueError(f'model must be a preset name or a path, got {values["model"]!r}')
        cfg['model'] = values['model']
    for key in ('natural_frequency_hz', 'damping_ratio'):
        if key in values:
            cfg[key] = _per_joint(values[key], key)
    for key in ('control_period_s', 'diagnostics_period_s', 'mass_scale'):
        if key in values:
            cfg[key] = _positive(values[key], key)
    if 'control_period_s' in cfg:
        period_ns = cfg['control_period_s'] * 1e9
        if abs(period_ns - round(period_ns)) > 1e-6:
            raise ValueError(f'control_period_s must be a whole number of ns, '
                             f'got {cfg["control_period_s"]!r}')
    if 'mode' in values:
        if values['mode'] not in MODES:
            raise ValueError(f"mode must be 'lockstep' or 'realtime', got {values['mode']!r}")
        cfg['mode'] = values['mode']
    if 'min_phase_margin_deg' in values:
        v = values['min_phase_margin_deg']
        if isinstance(v, (bool, str)) or v is None or not math.isfinite(float(v)):
            raise ValueError(f'min_phase_margin_deg must be a number, got {v!r}')
        cfg['min_phase_margin_deg'] = float(v)
    b_max = values.get('b_max')
    if b_max is not None and not (not np.isscalar(b_max) and len(b_max) == 0):
        cfg['b_max'] = _per_joint(b_max, 'b_max')
    q3 = values.get('q3_nominal_m')
    if q3 is not None and not (not np.isscalar(q3) and len(q3) == 0):
        cfg['q3_nominal_m'] = _positive(q3, 'q3_nominal_m')
    return ControllerConfig(**cfg)


def inertia_min(model, q3_nominal=None, grid=9):
    """
    Return (b_min (3,), q_argmin (3, 3)): min of B_ii(q) on a grid of the joint box.

    The box is dynamics.inertia_search_box(model, q3_nominal), the one worst_case_inertia
    searches.  A grid of `grid` points per joint, no
    refinement: it bounds how much stiffer than designed the PD loop becomes.
    """
    lo, hi, _ = dynamics.inertia_search_box(model, q3_nominal)
    axes = dynamics.box_axes(lo, hi, grid)
    best = np.full(3, np.inf)
    where = np.zeros((3, 3))
    for q in itertools.product(*axes):
        q = np.array(q)
        diag = np.diag(dynamics.mass_matrix(model, q))
        lower = diag < best
        best[lower] = diag[lower]
        where[lower] = q
    return best, where


class _Controller:
    kind = ''

    def __init__(self, model, config):
        self.model = model
        self.config = config
        self.joint_names = tuple(model.joint_names)

    def margin_warnings(self):
        """Return the warning strings of every reported loop (empty when all are fine)."""
        out = []
        for label, margins in self.margins.items():
            for name, m in zip(self.joint_names, margins):
                text = stability.margin_warning(m, f'{self.kind} {label} loop, joint {name}',
                                                self.config.min_phase_margin_deg)
                if text:
                    out.append(text)
        return out

    def design_phase_margins_deg(self):
        """Return the phase margins (3,) in deg of the loop as designed."""
        return np.array([m.phase_margin_deg for m in self.margins['design']])

    def _gain_lines(self):
        return [f'  joint {n}: kp = {self.kp[i]:.6g}, kd = {self.kd[i]:.6g} '
                f'(f_n = {self.config.natural_frequency_hz[i]:g} Hz, '
                f'zeta = {self.config.damping_ratio[i]:g})'
                for i, n in enumerate(self.joint_names)]

    def _margin_lines(self):
        cfg = self.config
        lines = [f'  sampled loop: T = {cfg.control_period_s * 1e3:g} ms, mode {cfg.mode} '
                 f'({cfg.delay_steps} step extra delay)']
        for label, margins in self.margins.items():
            for name, m in zip(self.joint_names, margins):
                lines.append(f'  {label} loop, joint {name}: {m.describe()}')
        return lines


class PdController(_Controller):
    """
    Decentralized PD designed on the worst-case inertia (seed §3, eqs. 20 and 25).

    b_max comes from config.b_max or, when None, from dynamics.worst_case_inertia.  The
    margins are reported for the designed loop (B = B_max) and for the stiffest one
    (B = min B_ii on the joint box: the gain there is B_max / B_min times the design).
    """

    kind = 'PD'

    def __init__(self, model, config):
        """Compute B_max (unless given), the gains and the loop margins."""
        super().__init__(model, config)
        q3 = config.q3_nominal_m
        if config.b_max is None:
            self.worst_case = dynamics.worst_case_inertia(model, q3)
            self.b_max = np.array(self.worst_case.b_max, dtype=float)
        else:
            self.worst_case = None
            self.b_max = np.array(config.b_max, dtype=float)
        self.b_min, self.q_argmin = inertia_min(model, q3)
        self.kp, self.kd = laws.pd_gains(self.b_max, config.natural_frequency_hz,
                                         config.damping_ratio)
        T, d = config.control_period_s, config.delay_steps
        self.margins = {
            'design': stability.joint_margins(self.kp, self.kd, self.b_max, T, d),
            'lowest-inertia': stability.joint_margins(self.kp, self.kd, self.b_min, T, d),
        }

    def compute(self, q, qd, q_d, qd_d=None, qdd_d=None):
        """Return tau (3,) = -kd qd - kp (q - q_d) (seed eq. 20; qd_d and qdd_d unused)."""
        return laws.pd(q, qd, q_d, self.kp, self.kd)

    def summary_lines(self):
        """Return the start-up report: B_max and where, gains, margins."""
        lines = [f'decentralized PD on model {self.model.name!r}']
        if self.worst_case is not None:
            lines.append('  B_max from worst_case_inertia (q3_nominal = '
                         f'{self.worst_case.q3_nominal}):')
            lines += ['    ' + s for s in self.worst_case.describe(self.joint_names)]
        else:
            lines.append(f'  B_max from parameter b_max: {self.b_max.tolist()}')
        lines += [f'  B_min[{n}] = {self.b_min[i]:.6g} at q = '
                  f'{np.array2string(self.q_argmin[i], precision=4)} (grid)'
                  for i, n in enumerate(self.joint_names)]
        return lines + self._gain_lines() + self._margin_lines()


class ComputedTorqueController(_Controller):
    """
    Computed torque on an estimate model.scaled(mass_scale) (seed §4, eq. 42).

    The outer loop is the PD on a unit inertia; with B^ = s B its loop gain is s, so the
    margins are reported for the design (s = 1) and, if it differs, the configured s.
    """

    kind = 'CT'

    def __init__(self, model, config):
        """Build the estimate, the outer-loop gains and the loop margins."""
        super().__init__(model, config)
        s = config.mass_scale
        self.model_hat = model if s == 1.0 else model.scaled(s)
        self.kp, self.kd = laws.computed_torque_gains(config.natural_frequency_hz,
                                                      config.damping_ratio)
        T, d = config.control_period_s, config.delay_steps
        ones = np.ones(3)
        self.margins = {'design': stability.joint_margins(self.kp, self.kd, ones, T, d)}
        if s != 1.0:
            self.margins[f'mass_scale {s:g}'] = stability.joint_margins(
                s * self.kp, s * self.kd, ones, T, d)

    def compute(self, q, qd, q_d, qd_d, qdd_d):
        """Return tau (3,) = n^ + B^ (qdd_d - kd (qd - qd_d) - kp (q - q_d)), seed eq. 42."""
        return laws.computed_torque(self.model_hat, q, qd, q_d, qd_d, qdd_d, self.kp, self.kd)

    def summary_lines(self):
        """Return the start-up report: estimate, gains, margins."""
        lines = [f'computed torque on model {self.model.name!r}, estimate '
                 f'{self.model_hat.name!r} (mass_scale {self.config.mass_scale:g})']
        return lines + self._gain_lines() + self._margin_lines()
