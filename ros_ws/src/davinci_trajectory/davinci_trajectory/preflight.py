"""
Pre-flight check of a reference: joint limits, singularity margins and joint speeds.

The whole path is sampled densely in s (configuration checks: reachability, joint limits,
distance to both singularities) and in t (joint speeds against the model's qd_max).
Offending samples are grouped into stretches, one per sub-path, and reported together in
one PreflightError naming the sub-path (index and kind), the s range and the t range of
each stretch.  Pure numpy; no ROS.
"""

from dataclasses import dataclass
import math
import re

from davinci_dynamics import kinematics
import numpy as np

_NUMBER = re.compile(r'[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?')


class PreflightError(ValueError):
    """The reference leaves the joint limits, comes too close to a singularity or too fast."""


@dataclass
class PreflightReport:
    """Summary of a passed check: sample count and the extreme values met (SI units)."""

    samples: int
    q_min: np.ndarray
    q_max: np.ndarray
    qd_peak: np.ndarray
    min_insertion_m: float
    min_cos_pitch: float

    def describe(self):
        """Return a one-line human-readable summary."""
        rng = ', '.join(f'[{lo:.4g}, {hi:.4g}]' for lo, hi in zip(self.q_min, self.q_max))
        return (f'pre-flight passed on {self.samples} samples: q in {rng}; '
                f'peak |qd| = {np.array2string(self.qd_peak, precision=4)}; '
                f'insertion >= {self.min_insertion_m:.4g} m, '
                f'|cos pitch| >= {self.min_cos_pitch:.4g}')


@dataclass
class _Hit:
    order: float      # s for configuration checks, t for speed checks
    s: float
    t: float
    index: int        # sub-path, 0-based; -1 for a step
    problems: tuple


def _category(text):
    """Return a problem text with its numbers blanked (the kind of problem)."""
    return _NUMBER.sub('#', text)


def _summarise(problems):
    """Merge problem texts of one kind: the first number becomes the range met."""
    by_kind = {}
    for text in problems:
        by_kind.setdefault(_category(text), []).append(text)
    out = []
    for texts in by_kind.values():
        firsts = [float(m.group()) for m in (_NUMBER.search(x) for x in texts) if m]
        text = texts[0]
        if firsts and min(firsts) != max(firsts):
            m = _NUMBER.search(text)
            text = f'{text[:m.start()]}{min(firsts):.6g} .. {max(firsts):.6g}{text[m.end():]}'
        out.append(text)
    return out


def _speed_problems(model, qd):
    out = []
    for i, name in enumerate(model.joint_names):
        limit = float(model.qd_max[i])
        if math.isfinite(limit) and abs(qd[i]) > limit:
            unit = 'm/s' if i == 2 else 'rad/s'
            out.append(f'{name} speed |qd| = {abs(qd[i]):.6g} {unit} above its limit {limit:g}')
    return out


def _stretches(hits):
    """Group hits (sorted by order) into runs of consecutive samples in one sub-path."""
    groups = []
    for hit, consecutive in hits:
        if groups and consecutive and groups[-1][-1].index == hit.index:
            groups[-1].append(hit)
        else:
            groups.append([hit])
    return groups


def _describe_stretch(reference, group):
    sub = reference.path.subpaths[group[0].index]
    s0 = min(h.s for h in group)
    s1 = max(h.s for h in group)
    t0 = min(h.t for h in group)
    t1 = max(h.t for h in group)
    problems = [p for h in group for p in h.problems]
    return (f'{sub.label}, s in [{s0:.6g}, {s1:.6g}] m (local [{s0 - sub.s_start:.6g}, '
            f'{s1 - sub.s_start:.6g}] of {sub.length:.6g} m), t in [{t0:.6g}, {t1:.6g}] s: '
            + '; '.join(_summarise(problems)))


def _check_step(reference, min_insertion_m, min_cos_pitch):
    model = reference.model
    q = reference.target
    problems = kinematics.check_configuration(model, q, min_insertion_m, min_cos_pitch)
    if problems:
        raise PreflightError(f'pre-flight check failed: step target q_d = {q.tolist()} '
                             f'for model {model.name!r}: ' + '; '.join(problems))
    insertion, cos_pitch = kinematics.singularity_margins(model, q)
    return PreflightReport(1, q.copy(), q.copy(), np.zeros(3), insertion, cos_pitch)


def preflight(reference, min_insertion_m=0.0, min_cos_pitch=0.0, samples=4001,
              check_velocity=True):
    """
    Check reference densely; return a PreflightReport or raise PreflightError.

    samples: number of samples in s (configurations) and in t (joint speeds), junctions
    and rest times included.  Unreachable samples (IK raises) count as violations.
    """
    if reference.kind == 'step':
        return _check_step(reference, min_insertion_m, min_cos_pitch)
    model = reference.model
    path = reference.path
    law = reference.time_law
    hits = []                           # (hit, consecutive with the previous hit)
    qs, qds, margins = [], [], []

    # Configurations along s.
    previous_bad = False
    for s in path.sample_s(samples):
        index = path.locate(s)[0]
        try:
            q = reference.configuration(s)
        except kinematics.UnreachableError as exc:
            problems = (f'unreachable ({exc})',)
        else:
            qs.append(q)
            margins.append(kinematics.singularity_margins(model, q))
            problems = tuple(kinematics.check_configuration(model, q, min_insertion_m,
                                                            min_cos_pitch))
        if problems:
            hits.append((_Hit(s, s, math.nan, index, problems), previous_bad))
        previous_bad = bool(problems)
    for hit, _ in hits:
        hit.t = reference.time_of(hit.s)

    # Joint speeds along t (a different grid: group these separately).
    speed_hits = []
    times = np.unique(np.concatenate((np.linspace(0.0, law.duration, samples),
                                      np.array(law.rest_times))))
    previous_bad = False
    for t in times:
        s = law.evaluate(t)[0]
        try:
            _, qd, _ = reference.sample(t)
        except (kinematics.UnreachableError, np.linalg.LinAlgError):
            previous_bad = False        # reported by the configuration pass
            continue
        qds.append(np.abs(qd))
        problems = tuple(_speed_problems(model, qd)) if check_velocity else ()
        if problems:
            speed_hits.append((_Hit(t, s, t, path.locate(s)[0], problems), previous_bad))
        previous_bad = bool(problems)

    groups = _stretches(hits) + _stretches(speed_hits)
    if groups:
        lines = [_describe_stretch(reference, g) for g in groups]
        raise PreflightError(
            f'pre-flight check failed: path {reference.name!r} with model {model.name!r} '
            f'(min_insertion_m = {min_insertion_m:g}, min_cos_pitch = {min_cos_pitch:g}) is '
            f'refused in {len(lines)} stretch(es):\n  - ' + '\n  - '.join(lines))
    qs = np.array(qs)
    margins = np.array(margins)
    return PreflightReport(
        samples=len(qs), q_min=qs.min(axis=0), q_max=qs.max(axis=0),
        qd_peak=np.max(np.array(qds), axis=0) if qds else np.zeros(3),
        min_insertion_m=float(margins[:, 0].min()), min_cos_pitch=float(margins[:, 1].min()))
