"""The installed recorder_node as a separate process: SIGINT, SIGTERM, SIGKILL + recovery."""

import os
from pathlib import Path
import signal
import subprocess
import time

from davinci_experiments.bag_writer import jazzy_typestore
from davinci_experiments.ros_fake_graph import FakeGraphPublisher
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rosbags.highlevel import AnyReader
import yaml

ROOT = Path(__file__).resolve().parents[1]
LIB = ROOT / 'ros_ws/install/davinci_experiments/lib/davinci_experiments'
RECORDER = LIB / 'recorder_node'
RECOVER = LIB / 'davinci-bag-recover'
PARAMS = ROOT / 'ros_ws/install/davinci_experiments/share/davinci_experiments/config/' \
    'recorder.yaml'
STEP_NS = 1_000_000
STEPS_PER_S = 700   # wall pacing of the fake graph (about 4300 messages/s)


def _env(domain_id):
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               PYTHONUNBUFFERED='1')
    return env


@pytest.fixture
def graph(monkeypatch):
    """Yield a factory of (FakeGraphPublisher, executor) on a given domain id (62-65)."""
    made = []

    def make(domain_id, namespace=''):
        monkeypatch.setenv('ROS_DOMAIN_ID', str(domain_id))
        monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        node = FakeGraphPublisher(context=ctx, namespace=namespace, diagnostics_every=100)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        made.append((ctx, node, executor))
        return node, executor
    yield make
    for ctx, node, executor in made:
        executor.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def _start_recorder(domain_id, bag, *extra):
    cmd = [str(RECORDER), '--ros-args', *extra, '-p', f'output_dir:={bag}']
    return subprocess.Popen(cmd, env=_env(domain_id), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _publish(node, executor, steps):
    """Publish ``steps`` steps paced at STEPS_PER_S; return {topic: [stamps]}."""
    assert node.wait_for_subscribers(lambda: executor.spin_once(timeout_sec=0.05),
                                     timeout_s=20.0), 'recorder did not subscribe'
    time.sleep(0.3)  # let every reader match, not only the first
    stamps = {}
    start = time.monotonic()
    for k in range(steps):
        for topic, msg in node.step_messages(k):
            node.pubs[topic].publish(msg)
            stamps.setdefault(topic, []).append(k * STEP_NS)
        while time.monotonic() - start < (k + 1) / STEPS_PER_S:
            time.sleep(0.0002)
    return stamps


def _bag_stamps(bag):
    out = {}
    with AnyReader([Path(bag)], default_typestore=jazzy_typestore()) as reader:
        for conn, t, _ in reader.messages():
            out.setdefault(conn.topic.rsplit('/', 1)[-1], []).append(t)
    return out


def _stop(proc, sig, timeout=20):
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f'recorder did not stop on {sig!r}:\n{out}')
    return proc.returncode, out


def _leaf(topic):
    return topic.rsplit('/', 1)[-1]


@pytest.mark.parametrize('sig,storage,domain_id,namespace', [
    (signal.SIGINT, 'mcap', 62, ''), (signal.SIGTERM, 'sqlite3', 63, '/arm2')])
def test_signal_closes_a_complete_bag(graph, tmp_path, sig, storage, domain_id, namespace):
    node, executor = graph(domain_id, namespace=namespace)
    node.publish_path(0)  # latched before the recorder starts
    bag = tmp_path / 'bag'
    args = ['-r', f'__ns:={namespace}'] if namespace else ['--params-file', str(PARAMS)]
    proc = _start_recorder(domain_id, bag, *args, '-p', f'storage:={storage}',
                           '-p', 'roll_period_s:=0.25',
                           '-p', 'metadata_json:=\'{"run_name": "proc"}\'')
    try:
        published = _publish(node, executor, 700)
        time.sleep(0.5)
        code, out = _stop(proc, sig)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert code == 0, out
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['version'] == 9
    assert meta['storage_identifier'] == storage
    assert meta['custom_data']['run_name'] == 'proc'
    assert len(meta['relative_file_paths']) == 3  # 0.7 s sim time, 0.25 s per file
    assert not [p for p in bag.iterdir() if p.is_dir()]
    names = {t['topic_metadata']['name'] for t in meta['topics_with_message_count']}
    assert f'{namespace}/joint_states' in names and '/clock' in names
    recorded = _bag_stamps(bag)
    for topic, stamps in published.items():
        assert recorded[_leaf(topic)] == stamps, topic
    assert recorded['reference_path'] == [0]
    assert meta['message_count'] == sum(len(s) for s in published.values()) + 1


def test_sigkill_then_recover_keeps_all_but_the_last_segment(graph, tmp_path):
    domain_id = 64
    node, executor = graph(domain_id)
    bag = tmp_path / 'killed'
    roll_s = 0.2
    proc = _start_recorder(domain_id, bag, '-p', f'roll_period_s:={roll_s}')
    try:
        steps = 1000
        published = _publish(node, executor, steps)
        time.sleep(1.0)  # the recorder takes its queue and closes the segment it rolled
        proc.kill()
        out, _ = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == -signal.SIGKILL
    assert (bag / 'killed_4').is_dir()  # the segment being written when killed
    rec = subprocess.run([str(RECOVER), str(bag)], env=_env(domain_id), capture_output=True,
                         text=True, timeout=60)
    assert rec.returncode == 0, rec.stdout + rec.stderr
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'][:4] == [f'killed_{i}.mcap' for i in range(4)]
    recorded = _bag_stamps(bag)
    t_last = (steps - 1) * STEP_NS
    # loss bound: one roll period of sim time (+ 20 steps for cross-topic delivery skew)
    bound = t_last - int(roll_s * 1e9) - 20 * STEP_NS
    for topic, stamps in published.items():
        old = [t for t in stamps if t < bound]
        got = recorded.get(_leaf(topic), [])
        assert got[:len(old)] == old, topic
        assert set(got) <= set(stamps)
        assert len(got) == len(set(got))
    assert meta['message_count'] == sum(len(v) for v in recorded.values())


def test_existing_output_dir_is_refused(tmp_path):
    bag = tmp_path / 'exists'
    bag.mkdir()
    proc = _start_recorder(65, bag)
    out, _ = proc.communicate(timeout=30)
    assert proc.returncode == 2
    assert 'exists already' in out
