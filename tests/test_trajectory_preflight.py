"""Pre-flight check: the presets pass, misplaced paths are refused with a precise message."""

import math
import re

from davinci_dynamics.model import load_model
from davinci_trajectory.preflight import preflight, PreflightError
from davinci_trajectory.reference import build_reference, load_path_file, ReferenceConfig
import numpy as np
import pytest


def run(model, config):
    ref = build_reference(model, config)
    return ref, preflight(ref, config.min_insertion_m, config.min_cos_pitch,
                          config.preflight_samples, config.check_velocity)


def stretches(message):
    """Return [(subpath number, kind, s0, s1, t0, t1, text)] parsed from a PreflightError."""
    pattern = re.compile(r'sub-path (\d) \((\w+)\), s in \[([^,]+), ([^\]]+)\] m .*?'
                         r't in \[([^,]+), ([^\]]+)\] s: (.*)')
    out = []
    for line in message.splitlines():
        m = pattern.search(line)
        if m:
            out.append((int(m[1]), m[2], *(float(m[k]) for k in range(3, 7)), m[7]))
    return out


@pytest.mark.parametrize('time_law', ['cubic', 'rest_at_corners'])
def test_default_preset_passes_with_default_model(time_law):
    model = load_model('default')
    _, report = run(model, ReferenceConfig(time_law=time_law))
    # Well inside the limits (yaw +-1.59, pitch +-0.93, insertion 0-0.24 m).
    assert np.all(report.q_min > [-0.1, -0.15, 0.13])
    assert np.all(report.q_max < [0.1, 0.15, 0.15])
    assert report.min_insertion_m > 0.13 and report.min_cos_pitch > 0.99
    assert np.all(report.qd_peak < model.qd_max)
    assert 'pre-flight passed' in report.describe()


def test_seed_preset_passes_with_seed_model_and_is_refused_by_default_model():
    run(load_model('seed'), ReferenceConfig(path_preset='seed'))
    with pytest.raises(PreflightError) as info:
        run(load_model('default'), ReferenceConfig(path_preset='seed'))
    found = stretches(str(info.value))
    assert {f[0] for f in found} == {1, 2, 3, 4, 5, 6}
    assert 'insertion' in str(info.value) and 'above its upper limit 0.24' in str(info.value)


def test_path_leaving_the_insertion_limit_is_refused_naming_subpath_and_s_range():
    """Pushed 10 cm deeper, only the bottom of the last semicircle passes 0.24 m."""
    model = load_model('default')
    geometry = load_path_file('default')
    p_alpha = (-0.2399, -0.008, -0.015)
    config = ReferenceConfig(p_alpha=p_alpha)
    with pytest.raises(PreflightError) as info:
        run(model, config)
    message = str(info.value)
    found = stretches(message)
    assert len(found) == 1, message
    number, kind, s0, s1, t0, t1, text = found[0]
    assert (number, kind) == (6, 'semicircle')
    assert 'insertion' in text and 'above its upper limit 0.24' in text
    # The true stretch, from the geometry: |p(s)| > 0.24 m.
    ref = build_reference(model, config)
    sub = ref.path.subpaths[5]
    s_fine = np.linspace(sub.s_start, sub.s_end, 200001)
    depth = np.array([np.linalg.norm(ref.placed.position(s)) for s in s_fine])
    bad = s_fine[depth > 0.24]
    step = ref.path.length / (config.preflight_samples - 1)
    assert s0 == pytest.approx(bad[0], abs=1.01 * step)
    assert s1 == pytest.approx(bad[-1], abs=1.01 * step)
    assert t0 == pytest.approx(ref.time_of(s0), rel=1e-4)
    assert t1 == pytest.approx(ref.time_of(s1), rel=1e-4)
    assert geometry['rho'] == ref.path.rho


def test_unreachable_and_singular_stretches_are_refused():
    """Sub-path 1 placed on the yaw axis: IK fails there (cos pitch = 0)."""
    model = load_model('seed')
    rho = 0.008
    config = ReferenceConfig(path_preset='default', p_alpha=(-rho, 0.0, 0.05))
    with pytest.raises(PreflightError) as info:
        run(model, config)
    found = stretches(str(info.value))
    first = [f for f in found if f[0] == 1]
    assert first and 'unreachable' in first[0][6] and 'yaw axis' in first[0][6]
    assert first[0][2] == 0.0 and first[0][3] == pytest.approx(0.01, abs=1e-4)


def test_too_fast_is_refused_on_joint_speed():
    model = load_model('default')
    with pytest.raises(PreflightError, match=r'speed \|qd\| = .* above its limit'):
        run(model, ReferenceConfig(t_f=0.05))
    run(model, ReferenceConfig(t_f=0.05, check_velocity=False))


def test_singularity_margin_thresholds():
    model = load_model('default')
    with pytest.raises(PreflightError, match='remote-centre singularity'):
        run(model, ReferenceConfig(min_insertion_m=0.135))
    with pytest.raises(PreflightError, match='yaw-axis singularity'):
        run(model, ReferenceConfig(min_cos_pitch=math.cos(0.05)))


def test_step_targets():
    model = load_model('default')
    ref, report = run(model, ReferenceConfig(kind='step', step_target=(0.5, 0.5, 0.12)))
    assert report.samples == 1
    with pytest.raises(PreflightError, match='step target.*pitch = 1 above its upper limit'):
        run(model, ReferenceConfig(kind='step', step_target=(1.0, 1.0, 0.12)))
    run(load_model('seed'), ReferenceConfig(kind='step', step_target=(1.0, 1.0, 1.0)))
