"""
The simulated arm: fixed-step integration of the forward dynamics with the effort held.

`Plant.step(tau)` integrates one control period [t_k, t_k+1] with RK4 and `substeps`
sub-steps, the effort held constant (zero-order hold).  Around the rigid-body model it adds
what a real drive train has, each optional and documented:

* effort saturation at the model's `tau_max` (counted per joint),
* viscous friction tau_f = -friction_viscous * qd,
* torque noise held per control period: the seed's band-limited white noise, a Gaussian
  sample of variance noise_power / T per period (Simulink's convention), seeded,
* joint position limits as perfectly inelastic hard stops: after every sub-step a joint
  past a limit is put back on it and its velocity into the stop is removed, so a joint
  can never tunnel through a limit, whatever the step,
* a brake (safe behaviour): q held, qd = 0, while engaged,
* measurement noise on the reported state only (seeded, one draw per control period).

Nothing here knows about ROS; the plant node and the offline closed loop both drive it.
"""

from dataclasses import dataclass, field
import math

import numpy as np

from .command_check import check_effort, CommandError
from .dynamics import forward_dynamics, kinetic_energy, potential_energy


def _vec3(value, name):
    arr = np.broadcast_to(np.asarray(value, dtype=float), (3,)).copy()
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name} must be finite, got {arr.tolist()}')
    return arr


@dataclass(frozen=True)
class PlantConfig:
    """Plant settings; vectors are (3,) per joint (scalars broadcast)."""

    control_period_s: float = 0.001
    substeps: int = 2
    q0: tuple = (0.0, 0.0, 0.12)
    qd0: tuple = (0.0, 0.0, 0.0)
    friction_viscous: tuple = (0.0, 0.0, 0.0)        # N m s/rad, N m s/rad, N s/m
    torque_noise_power: tuple = (0.0, 0.0, 0.0)      # (N m)^2 s: Simulink noise power
    torque_noise_seed: int = 1
    measurement_noise_std: tuple = (0.0, 0.0, 0.0)   # rad, rad, m on q
    measurement_noise_std_qd: tuple = (0.0, 0.0, 0.0)  # rad/s, rad/s, m/s on qd
    measurement_seed: int = 2
    hard_stops: bool = True
    saturate: bool = True
    period_ns: int = field(init=False)

    def __post_init__(self):
        """Check the settings once and derive the integer period in nanoseconds."""
        if not (math.isfinite(self.control_period_s) and self.control_period_s > 0):
            raise ValueError(f'control_period_s must be positive, got {self.control_period_s}')
        period_ns = round(self.control_period_s * 1e9)
        if abs(period_ns * 1e-9 - self.control_period_s) > 1e-15 or period_ns < 1:
            raise ValueError('control_period_s must be a whole number of nanoseconds, got '
                             f'{self.control_period_s}')
        if int(self.substeps) < 1:
            raise ValueError(f'substeps must be >= 1, got {self.substeps}')
        for name in ('q0', 'qd0', 'friction_viscous', 'torque_noise_power',
                     'measurement_noise_std', 'measurement_noise_std_qd'):
            value = _vec3(getattr(self, name), name)
            if name not in ('q0', 'qd0') and np.any(value < 0):
                raise ValueError(f'{name} must be >= 0, got {value.tolist()}')
            object.__setattr__(self, name, tuple(float(v) for v in value))
        object.__setattr__(self, 'period_ns', int(period_ns))
        object.__setattr__(self, 'substeps', int(self.substeps))


@dataclass
class StepResult:
    """What one control period did: effort actually applied and the events it saw."""

    tau_applied: np.ndarray
    saturated: np.ndarray
    hit_stop: np.ndarray


class Plant:
    """Integrate the arm's dynamics one control period at a time (see module docstring)."""

    def __init__(self, model, config=PlantConfig()):
        """Set the arm at config.q0, config.qd0 and t = 0; q0 must respect the limits."""
        self.model = model
        self.config = config
        self.q = np.array(config.q0, dtype=float)
        self.qd = np.array(config.qd0, dtype=float)
        if config.hard_stops:
            outside = (self.q < model.q_min) | (self.q > model.q_max)
            if np.any(outside):
                raise ValueError(f'initial q {self.q.tolist()} is outside the joint limits '
                                 f'[{model.q_min.tolist()}, {model.q_max.tolist()}]')
        self.k = 0
        self.braked = False
        self.saturation_count = np.zeros(3, dtype=int)
        self.stop_count = np.zeros(3, dtype=int)
        self.tau_applied = np.zeros(3)
        self._torque_rng = np.random.default_rng(config.torque_noise_seed)
        self._meas_rng = np.random.default_rng(config.measurement_seed)
        self._noise_std = np.sqrt(np.array(config.torque_noise_power) / config.control_period_s)
        self._friction = np.array(config.friction_viscous)
        self._meas_std = np.array(config.measurement_noise_std)
        self._meas_std_qd = np.array(config.measurement_noise_std_qd)
        self._measured = None

    @property
    def t_ns(self):
        """Return the current simulation time in integer nanoseconds (k * period_ns)."""
        return self.k * self.config.period_ns

    def state(self):
        """Return copies of the true (q, qd)."""
        return self.q.copy(), self.qd.copy()

    def measure(self):
        """
        Return the measured (q, qd) at the current step: true state plus seeded noise.

        The noise is drawn once per step, so calling this again before step() returns the
        same values (a republished state is the same state).
        """
        if self._measured is None or self._measured[0] != self.k:
            q, qd = self.state()
            if np.any(self._meas_std > 0):
                q = q + self._meas_rng.normal(0.0, 1.0, 3) * self._meas_std
            if np.any(self._meas_std_qd > 0):
                qd = qd + self._meas_rng.normal(0.0, 1.0, 3) * self._meas_std_qd
            self._measured = (self.k, q, qd)
        return self._measured[1].copy(), self._measured[2].copy()

    def energy(self):
        """Return the total mechanical energy, kinetic plus potential, in J."""
        return kinetic_energy(self.model, self.q, self.qd) + potential_energy(self.model, self.q)

    def engage_brake(self):
        """Engage the brake: velocity set to zero and q held until release_brake()."""
        self.braked = True
        self.qd[:] = 0.0

    def release_brake(self):
        """Release the brake."""
        self.braked = False

    def step(self, tau):
        """
        Integrate [t_k, t_k+1] with tau (3,) held; return the StepResult.

        Raises CommandError (nothing integrated) for an effort that is not three finite
        numbers: a bad command never reaches the integrator.
        """
        tau = check_effort(tau)
        model, cfg = self.model, self.config
        saturated = np.zeros(3, dtype=bool)
        if cfg.saturate:
            saturated = np.abs(tau) > model.tau_max
            tau = np.clip(tau, -model.tau_max, model.tau_max)
        self.saturation_count += saturated
        noise = self._torque_rng.normal(0.0, 1.0, 3) * self._noise_std \
            if np.any(self._noise_std > 0) else np.zeros(3)
        hit = np.zeros(3, dtype=bool)
        if self.braked:
            self.qd[:] = 0.0
            self.tau_applied = np.zeros(3)
        else:
            drive = tau + noise
            h = cfg.control_period_s / cfg.substeps
            q, qd = self.q, self.qd
            for _ in range(cfg.substeps):
                q, qd = self._rk4(q, qd, drive, h)
                if cfg.hard_stops:
                    q, qd, hit_now = self._hard_stop(q, qd)
                    hit |= hit_now
            if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
                raise FloatingPointError(f'integration diverged at t = {self.t_ns * 1e-9} s '
                                         f'(q = {q.tolist()}, qd = {qd.tolist()})')
            self.q, self.qd = q, qd
            self.tau_applied = tau
        self.stop_count += hit
        self.k += 1
        return StepResult(tau_applied=self.tau_applied.copy(), saturated=saturated, hit_stop=hit)

    def _accel(self, q, qd, drive):
        return forward_dynamics(self.model, q, qd, drive - self._friction * qd)

    def _rk4(self, q, qd, drive, h):
        a1 = self._accel(q, qd, drive)
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * a1
        a2 = self._accel(q2, v2, drive)
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * a2
        a3 = self._accel(q3, v3, drive)
        q4, v4 = q + h * v3, qd + h * a3
        a4 = self._accel(q4, v4, drive)
        q_new = q + (h / 6.0) * (qd + 2.0 * v2 + 2.0 * v3 + v4)
        qd_new = qd + (h / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        return q_new, qd_new

    def _hard_stop(self, q, qd):
        lo, hi = self.model.q_min, self.model.q_max
        below, above = q < lo, q > hi
        hit = below | above
        if np.any(hit):
            q = np.clip(q, lo, hi)
            qd = np.where(below & (qd < 0.0), 0.0, np.where(above & (qd > 0.0), 0.0, qd))
        return q, qd, hit


__all__ = ['CommandError', 'Plant', 'PlantConfig', 'StepResult']
