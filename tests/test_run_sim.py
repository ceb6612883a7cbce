"""The multi-process graph through scripts/run_sim.sh: runs, records, exits cleanly."""

import json
from pathlib import Path
import subprocess

from rosbags.highlevel import AnyReader

ROOT = Path(__file__).resolve().parents[1]


def test_run_sim_ct_suture_multiprocess(tmp_path):
    out = tmp_path / 'run'
    proc = subprocess.run(
        [str(ROOT / 'scripts' / 'run_sim.sh'), '--controller', 'ct', '--trajectory', 'suture',
         '--tf', '0.5', '--duration', '0.5', '--out', str(out), '--domain-id', '95'],
        capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    meta = json.loads((out / 'run.json').read_text())
    assert meta['spec']['controller'] == 'ct'
    for node in ('plant_node', 'computed_torque_node', 'trajectory_node', 'recorder_node'):
        log = (out / 'logs' / f'{node}.log').read_text()
        assert 'Traceback' not in log, log
    with AnyReader([out / 'bag']) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts['/joint_states'] == 501
    assert counts['/effort_command'] >= 500
    assert counts['/reference_path'] == 1


def test_run_sim_names_the_failed_node(tmp_path):
    out = tmp_path / 'bad'
    # a step target outside the default limits: the trajectory pre-flight refuses it
    proc = subprocess.run(
        [str(ROOT / 'scripts' / 'run_sim.sh'), '--controller', 'pd', '--trajectory', 'step',
         '--step-target', '0', '0', '0.5', '--tf', '0.2', '--no-record', '--out', str(out),
         '--domain-id', '96'], capture_output=True, text=True, timeout=240)
    assert proc.returncode != 0
    assert 'trajectory_node' in proc.stderr


def _bag_content(bag):
    with AnyReader([bag]) as reader:
        out = {}
        for conn, stamp, raw in reader.messages():
            out.setdefault(conn.topic, []).append((stamp, bytes(raw)))
    return out


def test_two_lockstep_runs_give_identical_bags(tmp_path):
    bags = []
    for i in (1, 2):
        out = tmp_path / f'run{i}'
        proc = subprocess.run(
            [str(ROOT / 'scripts' / 'run_sim.sh'), '--controller', 'pd', '--trajectory',
             'suture', '--tf', '1.0', '--duration', '0.3', '--torque-noise', '0.001',
             '--out', str(out), '--domain-id', str(96 + i)],
            capture_output=True, text=True, timeout=240)
        assert proc.returncode == 0, proc.stderr
        bags.append(_bag_content(out / 'bag'))
    assert set(bags[0]) == set(bags[1])
    assert len(bags[0]['/joint_states']) == 301
    for topic in bags[0]:
        # Messages of one publisher keep their order; messages with the same stamp from two
        # publishers (plant and trajectory diagnostics at t = 0) may arrive in either order.
        assert sorted(bags[0][topic]) == sorted(bags[1][topic]), topic
        if topic != '/diagnostics':
            assert bags[0][topic] == bags[1][topic], topic


def test_plant_node_exits_zero_on_sigint_and_sigterm():
    import os
    import signal
    import time
    exe = ROOT / 'ros_ws' / 'install' / 'davinci_dynamics' / 'lib' / 'davinci_dynamics' / 'plant_node'
    env = dict(os.environ, ROS_DOMAIN_ID='89', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    for sig in (signal.SIGINT, signal.SIGTERM):
        proc = subprocess.Popen([str(exe)], env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
        line = proc.stdout.readline()        # the start-up log line: waiting for peers
        assert 'lockstep plant' in line, line
        time.sleep(0.3)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=10)
        assert proc.returncode == 0, line + out
        assert 'Traceback' not in out
