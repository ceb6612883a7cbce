"""Model loading: presets, validation errors that name file, key and link."""

import copy

import numpy as np
import pytest
import yaml

from davinci_dynamics.model import ModelError, load_model, model_from_dict, model_path


@pytest.fixture()
def data():
    return yaml.safe_load(model_path('default').read_text())


def test_presets_load():
    default, seed = load_model('default'), load_model('seed')
    assert default.joint_names == ('yaw', 'pitch', 'insertion')
    assert default.q_max[2] == pytest.approx(0.24)
    assert np.isinf(seed.q_max[2]) and np.isinf(seed.q_min[2])
    assert default.gamma == pytest.approx(np.arcsin(0.4))
    assert default.b * np.sin(default.gamma) == pytest.approx(0.10)
    assert default.links[0].inertia[0, 0] > 0   # the physical sign, not the seed's typo
    with pytest.raises(Exception):
        default.e = 1.0   # frozen


def test_model_is_immutable():
    model = load_model('default')
    with pytest.raises(ValueError):
        model.links[0].com[0] = 1.0


def test_scaled_model():
    model = load_model('default')
    est = model.scaled(1.1)
    assert est.links[4].mass == pytest.approx(3.3)
    assert est.dh['masses'][4] == pytest.approx(3.3)
    assert np.allclose(est.links[1].inertia, 1.1 * model.links[1].inertia)
    with pytest.raises(ModelError):
        model.scaled(-1.0)


def test_seed_literal_link1_tensor_rejected(data):
    r, h, m = 0.05, 0.2, 3.0
    a = m * (3 * r * r + h * h) / 12
    data['links'][0]['inertia'] = [[-a, 0, 0], [0, m * r * r / 2, 0], [0, 0, a]]
    with pytest.raises(ModelError, match=r'links\[0\] \(link1\)\.inertia.*positive definite'):
        model_from_dict(data, source='seed_literal.yaml')


@pytest.mark.parametrize('mutate, pattern', [
    (lambda d: d['geometry'].pop('e'), r'geometry\.e: missing key'),
    (lambda d: d.pop('links'), r'links: missing key'),
    (lambda d: d['links'].pop(), r'links: must be a list of 5'),
    (lambda d: d['links'][2].__setitem__('mass', 0.0), r'links\[2\] \(link3\)\.mass: must be positive'),
    (lambda d: d['links'][1].__setitem__('com', [0.0, 1.0]), r'links\[1\] \(link2\)\.com: must be a list of 3'),
    (lambda d: d['links'][3].__setitem__('inertia', [[1, 0], [0, 1]]), r'links\[3\] \(link4\)\.inertia: must be a 3x3'),
    (lambda d: d['links'][3].__setitem__('inertia', [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), r'link4.*not symmetric'),
    (lambda d: d['links'][4].__setitem__('inertia', [[1, 0, 0], [0, 1, 0], [0, 0, 3]]), r'link5.*triangle'),
    (lambda d: d['limits'].__setitem__('position_min', [0.0, 0.0, 0.3]), r'insertion: lower limit 0\.3'),
    (lambda d: d['limits'].__setitem__('effort_max', [1.0, -1.0, 1.0]), r'effort_max: every entry'),
    (lambda d: d.__setitem__('gravity', [0, 0, 'down']), r'gravity: must be a list of 3 numbers'),
    (lambda d: d.__setitem__('joint_names', ['a', 'a', 'b']), r'joint_names'),
])
def test_bad_input_names_key(data, mutate, pattern):
    bad = copy.deepcopy(data)
    mutate(bad)
    with pytest.raises(ModelError, match=pattern) as err:
        model_from_dict(bad, source='bad.yaml')
    assert str(err.value).startswith('bad.yaml: ')


def test_bad_files(tmp_path):
    with pytest.raises(ModelError, match='cannot read'):
        load_model(str(tmp_path / 'missing.yaml'))
    broken = tmp_path / 'broken.yaml'
    broken.write_text('geometry: [unclosed\n')
    with pytest.raises(ModelError, match='broken.yaml: not valid YAML'):
        load_model(str(broken))
    with pytest.raises(ModelError, match='unknown model preset'):
        load_model('nonexistent')
