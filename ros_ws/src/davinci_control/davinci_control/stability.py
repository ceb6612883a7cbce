"""
Discrete-time stability margins of one joint's sampled PD loop (pure, no ROS imports).

Each joint is treated as the double integrator B q'' = u behind a zero-order hold of
period T: with x_k = (q_k, qd_k),

    x_{k+1} = A x_k + Gamma u_k,   A = [[1, T], [0, 1]],   Gamma = [T^2 / (2 B), T / B].

The PD acts on the sampled position and velocity, d whole periods late:
u_k = -(kp q_{k-d} + kd qd_{k-d}) (the reference does not change the loop).  Breaking the
loop at the plant input,

    L(z) = z^-d K (z I - A)^-1 Gamma
         = z^-d T (kp T (z + 1) + 2 kd (z - 1)) / (2 B (z - 1)^2),

and the closed-loop poles are the roots of 2 B z^d (z - 1)^2 + T (kp T (z + 1) + 2 kd (z - 1)).
Lockstep answers inside the period (d = 0); a real-time loop applies the answer to the
state at t_k from t_{k+1} on (d = 1).  The decentralized PD designed on B_max sees the
loop above with B = B_ii(q) <= B_max; computed torque with B^ = B is the same loop on a
unit inertia with kp = w_n^2, kd = 2 zeta w_n, and a mass-scale error B^ = s B multiplies
L by s.  As T -> 0 the loop tends to the continuous L(s) = (kd s + kp) / (B s^2), whose
phase margin is atan(2 zeta x) with x^2 = 2 zeta^2 + sqrt(4 zeta^4 + 1) (76.35 deg at
zeta = 1, crossover w_n sqrt(2 + sqrt(5))).
"""

from dataclasses import dataclass
import math

import numpy as np

DEFAULT_MIN_PHASE_MARGIN_DEG = 30.0
_SWEEP_POINTS = 4000
_THETA_MIN = 1e-7   # lowest normalized frequency w T swept (rad per sample)
_BISECTIONS = 80


@dataclass(frozen=True)
class LoopMargins:
    """
    Margins of one sampled loop.

    phase_margin_deg: smallest phase margin over the gain crossovers (deg; nan if |L|
    never reaches 1 below Nyquist).  crossover_rad_s: the gain crossover where it occurs.
    gain_margin: factor by which the loop gain can grow before the Nyquist plot reaches -1
    (inf when the phase never crosses -180 deg below Nyquist); gain_margin_db in dB.
    phase_crossover_rad_s: where that happens (nan if never).  pole_radius: largest
    closed-loop pole modulus; stable is pole_radius < 1.  period_s and delay_steps are the
    loop's sampling period (s) and extra delay (whole periods).
    """

    phase_margin_deg: float
    crossover_rad_s: float
    gain_margin: float
    gain_margin_db: float
    phase_crossover_rad_s: float
    pole_radius: float
    stable: bool
    period_s: float
    delay_steps: int

    def describe(self):
        """Return a one-line human-readable summary."""
        gm = 'inf' if math.isinf(self.gain_margin) else f'{self.gain_margin_db:.1f} dB'
        return (f'phase margin {self.phase_margin_deg:.1f} deg at '
                f'{self.crossover_rad_s / (2 * math.pi):.1f} Hz, gain margin {gm}, '
                f'pole radius {self.pole_radius:.4f} '
                f'({"stable" if self.stable else "UNSTABLE"}; T = {self.period_s * 1e3:g} ms, '
                f'{self.delay_steps} step delay)')


def loop_transfer(z, kp, kd, inertia, period_s, delay_steps=0):
    """
    Return L(z) of the sampled PD loop broken at the plant input (complex, z's shape).

    z: complex points; kp in N m/rad (N/m), kd in N m s/rad (N s/m), inertia B in kg m^2
    (kg), period_s T in s, delay_steps d >= 0 whole periods of extra delay.
    """
    z = np.asarray(z, dtype=complex)
    T = float(period_s)
    num = T * (kp * T * (z + 1.0) + 2.0 * kd * (z - 1.0))
    return num / (2.0 * inertia * (z - 1.0) ** 2) * z ** (-int(delay_steps))


def closed_loop_poles(kp, kd, inertia, period_s, delay_steps=0):
    """Return the closed-loop poles (d + 2,) in the z-plane (arguments as loop_transfer)."""
    T = float(period_s)
    d = int(delay_steps)
    # 2 B z^d (z^2 - 2 z + 1) + (kp T^2 + 2 kd T) z + (kp T^2 - 2 kd T)
    coeffs = np.zeros(d + 3)
    coeffs[:3] = 2.0 * inertia * np.array([1.0, -2.0, 1.0])
    coeffs[-2] += kp * T ** 2 + 2.0 * kd * T
    coeffs[-1] += kp * T ** 2 - 2.0 * kd * T
    return np.roots(coeffs)


def loop_margins(kp, kd, inertia, period_s, delay_steps=0):
    """
    Return the LoopMargins of one joint's sampled PD loop.

    kp (N m/rad or N/m) > 0, kd (N m s/rad or N s/m) > 0, inertia B (kg m^2 or kg) > 0,
    period_s T (s) > 0, delay_steps d: whole periods of extra delay (0 lockstep, 1 real time).
    Sweeps z = exp(j w T) for w T in (0, pi], refines each crossing by bisection.
    """
    for value, name in ((kp, 'kp'), (kd, 'kd'), (inertia, 'inertia'), (period_s, 'period_s')):
        if not (math.isfinite(value) and value > 0.0):
            raise ValueError(f'{name} must be finite and positive, got {value!r}')
    if int(delay_steps) != delay_steps or delay_steps < 0:
        raise ValueError(f'delay_steps must be a non-negative integer, got {delay_steps!r}')
    T = float(period_s)
    d = int(delay_steps)

    def L(theta):
        return loop_transfer(np.exp(1j * np.asarray(theta)), kp, kd, inertia, T, d)

    theta = np.concatenate((np.geomspace(_THETA_MIN, 1e-2, _SWEEP_POINTS // 4, endpoint=False),
                            np.linspace(1e-2, math.pi, _SWEEP_POINTS)))
    values = L(theta)
    # Near w = 0, L ~ -(kp / B) / w^2 - j (kd / B) / w: the phase starts just above -180 deg.
    phase = np.unwrap(np.angle(values))

    def refine(f, lo, hi):
        f_lo = f(lo)
        for _ in range(_BISECTIONS):
            mid = 0.5 * (lo + hi)
            f_mid = f(mid)
            if (f_mid > 0) == (f_lo > 0):
                lo, f_lo = mid, f_mid
            else:
                hi = mid
        return 0.5 * (lo + hi)

    def unwrapped_phase(th, k):
        raw = float(np.angle(L(th)))
        return phase[k] + (raw - phase[k] + math.pi) % (2 * math.pi) - math.pi

    # Gain crossovers: |L| = 1.
    mag = np.abs(values) - 1.0
    best_pm, best_wc = math.nan, math.nan
    for k in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        th = refine(lambda t: abs(L(t)) - 1.0, theta[k], theta[k + 1])
        pm = math.degrees(unwrapped_phase(th, k)) + 180.0
        if math.isnan(best_pm) or pm < best_pm:
            best_pm, best_wc = pm, th / T
    # Phase crossovers: L on the negative real axis (Im L = 0, Re L < 0), Nyquist included.
    imag = values.imag
    gm, w_gm = math.inf, math.nan
    crossings = [refine(lambda t: float(L(t).imag), theta[k], theta[k + 1])
                 for k in np.nonzero(np.sign(imag[:-1]) != np.sign(imag[1:]))[0]]
    crossings.append(math.pi)   # L(-1) is real: a crossing when it is negative
    for th in crossings:
        val = complex(L(th))
        if val.real < 0.0 and 1.0 / abs(val) < gm:
            gm, w_gm = 1.0 / abs(val), th / T
    radius = float(np.max(np.abs(closed_loop_poles(kp, kd, inertia, T, d))))
    gm_db = math.inf if math.isinf(gm) else 20.0 * math.log10(gm)
    return LoopMargins(phase_margin_deg=best_pm, crossover_rad_s=best_wc, gain_margin=gm,
                       gain_margin_db=gm_db, phase_crossover_rad_s=w_gm, pole_radius=radius,
                       stable=radius < 1.0, period_s=T, delay_steps=d)


def design_margins(natural_frequency_hz, damping_ratio, period_s, delay_steps=0,
                   gain_ratio=1.0):
    """
    Return LoopMargins of the designed loop: unit inertia, kp = w_n^2, kd = 2 zeta w_n.

    natural_frequency_hz (Hz), damping_ratio (-), period_s (s), delay_steps (periods).
    gain_ratio: the actual loop gain over the design one, B_design / B_actual (PD on
    B_max: B_max / B_ii(q) >= 1; computed torque with B^ = s B: s).
    """
    w_n = 2.0 * math.pi * float(natural_frequency_hz)
    zeta = float(damping_ratio)
    return loop_margins(gain_ratio * w_n ** 2, gain_ratio * 2.0 * zeta * w_n, 1.0,
                        period_s, delay_steps)


def joint_margins(kp, kd, inertia, period_s, delay_steps=0):
    """Return a list of LoopMargins, one per joint, for gains and inertias (n,) each."""
    kp, kd, inertia = np.broadcast_arrays(np.asarray(kp, dtype=float),
                                          np.asarray(kd, dtype=float),
                                          np.asarray(inertia, dtype=float))
    return [loop_margins(float(kp[i]), float(kd[i]), float(inertia[i]), period_s, delay_steps)
            for i in range(kp.size)]


def continuous_phase_margin_deg(damping_ratio):
    """Return the phase margin (deg) of the continuous PD loop (kd s + kp) / (B s^2)."""
    zeta = float(damping_ratio)
    x = math.sqrt(2.0 * zeta ** 2 + math.sqrt(4.0 * zeta ** 4 + 1.0))
    return math.degrees(math.atan(2.0 * zeta * x))


def continuous_crossover_ratio(damping_ratio):
    """Return w_c / w_n of the continuous PD loop (sqrt(2 + sqrt(5)) at zeta = 1)."""
    zeta = float(damping_ratio)
    return math.sqrt(2.0 * zeta ** 2 + math.sqrt(4.0 * zeta ** 4 + 1.0))


def margin_warning(margins, label='', min_phase_margin_deg=DEFAULT_MIN_PHASE_MARGIN_DEG):
    """
    Return a warning string if the loop is unstable or its margin is low, else None.

    margins: a LoopMargins; label names the loop in the message (e.g. the joint);
    min_phase_margin_deg: threshold in degrees (default 30).
    """
    where = f'{label}: ' if label else ''
    setting = f'T = {margins.period_s * 1e3:g} ms, {margins.delay_steps} step delay'
    if not margins.stable:
        pm = ('no gain crossover below Nyquist' if math.isnan(margins.phase_margin_deg)
              else f'phase margin {margins.phase_margin_deg:.1f} deg')
        return (f'{where}closed loop UNSTABLE at {setting} (pole radius '
                f'{margins.pole_radius:.4f} >= 1, {pm}); lower natural_frequency_hz or the '
                'period')
    if math.isnan(margins.phase_margin_deg):
        return f'{where}no gain crossover below Nyquist at {setting}'
    if margins.phase_margin_deg < min_phase_margin_deg:
        return (f'{where}phase margin {margins.phase_margin_deg:.1f} deg is below '
                f'{min_phase_margin_deg:g} deg at {setting} (crossover '
                f'{margins.crossover_rad_s / (2 * math.pi):.1f} Hz)')
    return None
