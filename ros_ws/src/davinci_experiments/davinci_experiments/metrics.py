"""
Tracking metrics of a recorded run; pure numpy.

Conventions: errors are desired minus actual (e = q_d − q, ė = q̇_d − q̇), in rad, rad/s
for the revolute joints and m, m/s for the insertion.  Step metrics are defined only for
step-like joints (see :func:`step_segment`), else they are None.
"""

import math

import numpy as np

SETTLING_BAND = 0.02


def rms(x):
    """Return the root mean square of an array (NaN-free values only), or None if empty."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def max_abs(x):
    """Return max |x| over the finite values of an array, or None if empty."""
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.max(np.abs(x))) if x.size else None


def constant_tail_start(r, atol=1e-12, rtol=1e-9):
    """Return the first index from which the reference r (N,) equals its final value."""
    r = np.asarray(r, dtype=float)
    tol = atol + rtol * abs(r[-1])
    off = np.flatnonzero(np.abs(r - r[-1]) > tol)
    return int(off[-1] + 1) if off.size else 0


def step_segment(t, y, r, min_tail_fraction=0.2, min_amplitude=1e-6):
    """
    Return (c, amplitude) when joint (t, y, r) (N,) is step-like, else None.

    Step-like: the reference is constant from index c to the end, that tail covers at
    least ``min_tail_fraction`` of the run, the step amplitude A = r_final − y(t_c) is at
    least ``min_amplitude``, and the reference reaches its final value by a jump rather
    than by a smooth approach: c == 0 (a step from the initial state) or the last jump
    |r[c] − r[c−1]| is at least half the largest distance max |r[:c] − r_final|.
    """
    t, y, r = (np.asarray(a, dtype=float) for a in (t, y, r))
    if t.size < 3:
        return None
    c = constant_tail_start(r)
    if c >= t.size - 2 or t[-1] - t[c] < min_tail_fraction * (t[-1] - t[0]):
        return None
    amplitude = r[-1] - y[c]
    if not abs(amplitude) >= min_amplitude:
        return None
    if c > 0 and abs(r[c] - r[c - 1]) < 0.5 * np.max(np.abs(r[:c] - r[c])):
        return None
    return c, float(amplitude)


def step_metrics(t, y, r, band=SETTLING_BAND):
    """
    Return overshoot (%), settling time (s) and steady-state error of a step-like joint.

    ``t``, ``y`` (actual), ``r`` (reference) have shape (N,).  Overshoot is the largest
    excursion beyond the final reference as a percentage of the step amplitude |A|
    (0 when the response never crosses it).  Settling time is measured from the step
    (t_c) to the last exit of the ±band·|A| band around the final reference, linearly
    interpolated between samples; None if the response is outside the band at the end.
    Steady-state error is r_final − mean(y) over the last 10 % of the constant tail.
    Returns None when the joint is not step-like (:func:`step_segment`).
    """
    seg = step_segment(t, y, r)
    if seg is None:
        return None
    c, amplitude = seg
    t, y, r = (np.asarray(a, dtype=float)[c:] for a in (t, y, r))
    final = r[-1]
    sign = math.copysign(1.0, amplitude)
    overshoot = max(0.0, float(np.max(sign * (y - final)))) / abs(amplitude) * 100.0
    err = np.abs(y - final)
    limit = band * abs(amplitude)
    outside = np.flatnonzero(err > limit)
    if outside.size == 0:
        settling = 0.0
    elif outside[-1] == err.size - 1:
        settling = None
    else:
        k = int(outside[-1])
        frac = (err[k] - limit) / (err[k] - err[k + 1]) if err[k] != err[k + 1] else 1.0
        settling = float(t[k] + frac * (t[k + 1] - t[k]) - t[0])
    tail = max(1, int(math.ceil(0.1 * y.size)))
    return {
        'overshoot_pct': overshoot,
        'settling_time_s': settling,
        'steady_state_error': float(final - np.mean(y[-tail:])),
        'step_time_s': float(t[0]),
        'step_amplitude': float(amplitude),
    }


def saturation_counts(effort, limits, rtol=1e-9):
    """Return per-joint counts of samples where |effort| (N, n) reaches limits (n,)."""
    effort = np.asarray(effort, dtype=float)
    limits = np.asarray(limits, dtype=float)
    hit = np.abs(effort) >= limits * (1.0 - rtol)
    hit &= np.isfinite(limits)
    return [int(n) for n in hit.sum(axis=0)]


def _find_key(obj, key):
    if isinstance(obj, dict):
        if key in obj:
            return obj[key]
        for value in obj.values():
            found = _find_key(value, key)
            if found is not None:
                return found
    elif isinstance(obj, list):
        for value in obj:
            found = _find_key(value, key)
            if found is not None:
                return found
    return None


def effort_limits(config, n):
    """Return the effort limits (n,) named ``tau_max`` anywhere in a run config, or None."""
    value = _find_key(config, 'tau_max')
    if value is None:
        return None
    try:
        limits = np.array([float(v) for v in value], dtype=float)
    except (TypeError, ValueError):
        return None
    return limits if limits.shape == (n,) else None


def _parse_count(text, n):
    """Return (total, per-joint list or None) from a saturation_count diagnostic value."""
    parts = str(text).replace('[', ' ').replace(']', ' ').replace(',', ' ').split()
    try:
        values = [int(float(p)) for p in parts]
    except ValueError:
        return None
    if len(values) == 1:
        return values[0], None
    if len(values) == n:
        return sum(values), values
    return None


def plant_saturation(diagnostics, n):
    """
    Return (total, per-joint or None) from the plant's last ``saturation_count``, or None.

    ``diagnostics`` maps status name -> {'hardware_id', 'values'}; a status whose name or
    hardware id contains 'plant' is preferred over any other status with the key.
    """
    candidates = [(('plant' in name.lower() or 'plant' in str(s.get('hardware_id')).lower()),
                   s['values']['saturation_count'])
                  for name, s in diagnostics.items() if 'saturation_count' in s['values']]
    candidates.sort(key=lambda c: not c[0])
    for _, text in candidates:
        parsed = _parse_count(text, n)
        if parsed is not None:
            return parsed
    return None


def joint_metrics(t, q, qd, q_d, qd_d, effort):
    """Return one dict per joint of the error, step and effort metrics (arrays (N, n))."""
    e = np.asarray(q_d, dtype=float) - np.asarray(q, dtype=float)
    ed = np.asarray(qd_d, dtype=float) - np.asarray(qd, dtype=float)
    out = []
    for j in range(e.shape[1]):
        m = {
            'rms_position_error': rms(e[:, j]),
            'max_position_error': max_abs(e[:, j]),
            'rms_velocity_error': rms(ed[:, j]),
            'max_velocity_error': max_abs(ed[:, j]),
            'peak_effort': max_abs(effort[:, j]),
            'rms_effort': rms(effort[:, j]),
        }
        step = step_metrics(t, q[:, j], q_d[:, j])
        m['step_like'] = step is not None
        for key in ('overshoot_pct', 'settling_time_s', 'steady_state_error'):
            m[key] = step[key] if step else None
        out.append(m)
    return out


def run_metrics(run):
    """Return the metrics dict of a RunData (see docs/recording.md for every key)."""
    n = run.q.shape[1]
    joints = joint_metrics(run.t, run.q, run.qd, run.q_d, run.qd_d, run.effort)
    names = list(run.joint_names) or [f'joint{j}' for j in range(n)]
    result = {
        'name': run.name,
        'bag': run.bag,
        'samples': int(run.t.size),
        'duration_s': float(run.t[-1] - run.t[0]) if run.t.size else 0.0,
        'joints': dict(zip(names, joints)),
    }
    saturation = plant_saturation(run.diagnostics, n)
    if saturation is not None:
        total, per_joint = saturation
        result['saturation'] = {'source': 'diagnostics', 'total': total,
                                'per_joint': dict(zip(names, per_joint)) if per_joint else None}
    else:
        limits = effort_limits(run.config, n)
        if limits is not None:
            counts = saturation_counts(run.effort, limits)
            result['saturation'] = {'source': 'effort_limits', 'total': sum(counts),
                                    'per_joint': dict(zip(names, counts))}
        else:
            result['saturation'] = {'source': 'unavailable', 'total': None, 'per_joint': None}
    if run.p_tip is not None:
        dist = np.linalg.norm(run.p_ref - run.p_tip, axis=1)
        result['tip_error'] = {'rms': rms(dist), 'max': max_abs(dist), 'samples': int(dist.size)}
    else:
        result['tip_error'] = None
    return result
