"""davinci-analyze on synthetic bags: outputs, run names, overlays and error paths."""

import json
import math
import os
from pathlib import Path
import subprocess

from davinci_experiments.analyze_cli import main
from davinci_experiments.bag_io import BagReadError, read_run
from davinci_experiments.bag_writer import SegmentedBagWriter, STREAM_QOS
from davinci_experiments.synthetic_bags import MessageFactory, write_run_bag
import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ANALYZE = ROOT / 'ros_ws/install/davinci_experiments/lib/davinci_experiments/davinci-analyze'
MS = 1_000_000
PNG = b'\x89PNG\r\n\x1a\n'


def step(t, zeta, wn):
    """Return the unit step response of a second-order system at times t (s)."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    damped = np.cos(wd * t) + zeta / math.sqrt(1 - zeta ** 2) * np.sin(wd * t)
    return 1 - np.exp(-zeta * wn * t) * damped


def make_bag(path, zeta, run_name=None, n=2000, tau_max=None, saturation=None, **kw):
    """Write a step-response run (all joints); return the bag path."""
    t_ns = np.arange(n, dtype=np.int64) * MS
    t = t_ns * 1e-9
    y = step(t, zeta, 2 * math.pi * 2.0)
    target = np.array([0.2, -0.1, 0.05])
    q = y[:, None] * target
    q_d = np.tile(target, (n, 1))
    qd = np.gradient(q, t, axis=0)
    effort = np.clip(40 * (q_d - q), -2.0, 2.0)
    p_ref = np.tile([0.0, 0.0, -0.1], (n, 1)) + q_d
    p_tip = np.tile([0.0, 0.0, -0.1], (n, 1)) + q
    custom = {}
    config = {'controller': 'pd', 'zeta': zeta}
    if run_name:
        config['run_name'] = run_name
        custom['run_name'] = run_name
    if tau_max is not None:
        config['plant'] = {'tau_max': tau_max}
    custom['run_config'] = json.dumps(config)
    diagnostics = [(int(t_ns[-1]), 'plant_node: lockstep', {'saturation_count': saturation})] \
        if saturation is not None else ()
    return write_run_bag(path, t_ns, q, qd, effort, q_d, p_tip=p_tip, p_ref=p_ref,
                         custom_data=custom, diagnostics=diagnostics, **kw)


def test_single_run_outputs(tmp_path, capsys):
    bag = make_bag(tmp_path / 'bag_pd', 0.5, run_name='pd_run', tau_max=[2.0, 2.0, 2.0])
    out = tmp_path / 'out'
    assert main([str(bag), '--out', str(out)]) == 0
    assert 'pd_run' in capsys.readouterr().out
    report = json.loads((out / 'metrics.json').read_text())
    (run,) = report['runs']
    assert run['name'] == 'pd_run'
    assert run['samples'] == 2000
    expected_os = 100 * math.exp(-0.5 * math.pi / math.sqrt(0.75))
    for joint in ('yaw', 'pitch', 'insertion'):
        m = run['joints'][joint]
        assert m['step_like'] is True
        assert m['overshoot_pct'] == pytest.approx(expected_os, abs=0.02)
        assert m['settling_time_s'] == pytest.approx(4 / (0.5 * 2 * math.pi * 2.0), rel=0.25)
        assert abs(m['steady_state_error']) < 1e-6
    assert run['joints']['yaw']['peak_effort'] == pytest.approx(2.0)
    assert run['saturation']['source'] == 'effort_limits'
    assert run['saturation']['total'] > 0
    assert run['tip_error']['max'] == pytest.approx(np.linalg.norm([0.2, -0.1, 0.05]))
    md = (out / 'metrics.md').read_text()
    assert '## pd_run' in md and '| yaw |' in md and 'Comparison' not in md
    for name in ('joint_errors', 'velocity_errors', 'efforts', 'tip_path_3d'):
        png = out / 'pd_run' / f'{name}.png'
        assert png.read_bytes()[:8] == PNG, name
    assert report['comparison_figures'] == []


def test_several_runs_overlay_and_compare(tmp_path):
    bags = [make_bag(tmp_path / 'a', 0.5, run_name='pd', saturation=5),
            make_bag(tmp_path / 'ct_dir', 0.9),   # no run_name: directory name
            make_bag(tmp_path / 'c', 0.7, run_name='pd', storage='sqlite3')]
    out = tmp_path / 'out'
    assert main([str(b) for b in bags] + ['--out', str(out)]) == 0
    report = json.loads((out / 'metrics.json').read_text())
    assert [r['name'] for r in report['runs']] == ['pd', 'ct_dir', 'pd_2']
    assert report['runs'][0]['saturation'] == {'source': 'diagnostics', 'total': 5,
                                               'per_joint': None}
    os_pd = report['runs'][0]['joints']['yaw']['overshoot_pct']
    os_ct = report['runs'][1]['joints']['yaw']['overshoot_pct']
    assert os_ct == pytest.approx(100 * math.exp(-0.9 * math.pi / math.sqrt(1 - 0.81)),
                                  abs=0.02)
    assert os_pd > os_ct
    md = (out / 'metrics.md').read_text()
    assert '## Comparison' in md
    assert md.count('| pd |') == 1 and '| ct_dir |' in md and '| pd_2 |' in md
    assert sorted(report['comparison_figures']) == sorted(
        f'compare_{n}.png' for n in ('joint_errors', 'velocity_errors', 'efforts',
                                     'tip_path_3d'))
    for name in report['comparison_figures']:
        assert (out / name).read_bytes()[:8] == PNG
    assert (out / 'pd_2' / 'joint_errors.png').exists()


def test_namespaced_bag(tmp_path):
    bag = make_bag(tmp_path / 'ns', 0.5, namespace='arm1')
    assert read_run(bag).q.shape == (2000, 3)
    assert read_run(bag, namespace='/arm1').name == 'ns'
    with pytest.raises(BagReadError, match='missing needed topics'):
        read_run(bag, namespace='arm2')


def _analyze_error(capsys, *args):
    code = main([str(a) for a in args])
    return code, capsys.readouterr().err


def test_error_paths(tmp_path, capsys):
    out = tmp_path / 'out'
    code, err = _analyze_error(capsys, tmp_path / 'missing', '--out', out)
    assert code == 2 and 'missing: no such bag' in err

    (tmp_path / 'plain_dir').mkdir()
    code, err = _analyze_error(capsys, tmp_path / 'plain_dir', '--out', out)
    assert code == 2 and 'metadata.yaml missing' in err and 'plain_dir' in err

    f = MessageFactory()
    with SegmentedBagWriter(tmp_path / 'no_ref') as writer:
        js = writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [STREAM_QOS])
        writer.write(js, 0, f.serialize(f.joint_state(0, [0, 0, 0], [0, 0, 0], [0, 0, 0])))
    code, err = _analyze_error(capsys, tmp_path / 'no_ref', '--out', out)
    assert code == 2 and "missing needed topics ['reference']" in err and 'no_ref' in err

    with SegmentedBagWriter(tmp_path / 'empty') as writer:
        writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [STREAM_QOS])
    code, err = _analyze_error(capsys, tmp_path / 'empty', '--out', out)
    assert code == 2 and 'empty bag' in err and 'empty' in err

    bad = make_bag(tmp_path / 'broken', 0.5, n=200)
    storage = bad / 'broken_0.mcap'
    storage.write_bytes(storage.read_bytes()[:100])
    good = make_bag(tmp_path / 'good', 0.5, n=200)
    code, err = _analyze_error(capsys, good, bad, '--out', out)
    assert code == 2 and 'broken: unreadable bag' in err
    assert not (out / 'metrics.json').exists()


def test_installed_executable_exit_codes(tmp_path):
    bag = make_bag(tmp_path / 'exe', 0.6, n=500)
    env = dict(os.environ, MPLBACKEND='Agg')
    ok = subprocess.run([str(ANALYZE), str(bag), '--out', str(tmp_path / 'o'), '--no-figures'],
                        capture_output=True, text=True, env=env, timeout=120)
    assert ok.returncode == 0, ok.stderr
    assert json.loads((tmp_path / 'o' / 'metrics.json').read_text())['runs'][0]['name'] == 'exe'
    bad = subprocess.run([str(ANALYZE), str(tmp_path / 'nope'), '--out', str(tmp_path / 'o')],
                         capture_output=True, text=True, env=env, timeout=120)
    assert bad.returncode == 2
    assert 'nope: no such bag' in bad.stderr
    usage = subprocess.run([str(ANALYZE)], capture_output=True, text=True, env=env, timeout=60)
    assert usage.returncode == 2 and 'usage' in usage.stderr
