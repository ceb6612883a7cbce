"""RecorderNode in-process: counts, stamps, payloads, latched path, namespaces, determinism."""

import json
from pathlib import Path
import time

from davinci_experiments.bag_writer import jazzy_typestore
from davinci_experiments.recorder_node import RecorderNode
from davinci_experiments.ros_fake_graph import FakeGraphPublisher
import pytest
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from std_msgs.msg import Float64
import yaml

STEPS = 400


@pytest.fixture
def ros_env(monkeypatch):
    """Isolate the ROS graph of these tests (domain ids 60 and 61, localhost only)."""
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

    def make(domain_id):
        monkeypatch.setenv('ROS_DOMAIN_ID', str(domain_id))
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=domain_id)
        contexts.append(ctx)
        return ctx
    contexts = []
    yield make
    for ctx in contexts:
        ctx.try_shutdown()


def _spin_until(executor, predicate, timeout_s=10.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        executor.spin_once(timeout_sec=0.01)
    return predicate()


def _read_bag(bag):
    """Return ({topic: [(t, payload)]}, custom_data) of a bag."""
    out = {}
    with AnyReader([Path(bag)], default_typestore=jazzy_typestore()) as reader:
        for conn in reader.connections:
            out.setdefault(conn.topic, [])
        for conn, t, raw in reader.messages():
            out[conn.topic].append((t, bytes(raw)))
    meta = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())
    return out, meta['rosbag2_bagfile_information']['custom_data'] or {}


def _record(ctx, bag, namespace='', steps=STEPS, extra=None, overrides=()):
    """Publish ``steps`` deterministic steps into a RecorderNode; return what was published."""
    graph = FakeGraphPublisher(context=ctx, namespace=namespace, diagnostics_every=50)
    executor = EventsExecutor(context=ctx)
    executor.add_node(graph)
    graph.publish_path(0)  # before the recorder exists: only transient local gets it
    params = [Parameter('output_dir', value=str(bag)), Parameter('roll_period_s', value=0.1),
              Parameter('discovery_period_s', value=0.05)] + list(overrides)
    recorder = RecorderNode(context=ctx, namespace=namespace, parameter_overrides=params)
    executor.add_node(recorder)
    published = {}
    try:
        assert graph.wait_for_subscribers(lambda: executor.spin_once(timeout_sec=0.01))
        if extra is not None:
            assert _spin_until(executor, lambda: extra.get_subscription_count() > 0)
        assert _spin_until(executor, lambda: recorder.counts.get(
            recorder.resolve_topic_name('reference_path')) == 1)
        total = 1
        for k in range(steps):
            for topic, msg in graph.step_messages(k):
                graph.pubs[topic].publish(msg)
                published.setdefault(topic, []).append(msg)
                total += 1
            if extra is not None and k % 100 == 7:
                # unstamped: stamped with the latest /clock the recorder holds
                assert _spin_until(executor, lambda: recorder.clock_ns == k * 1_000_000)
                extra.publish(Float64(data=float(k)))
                published.setdefault('extra', []).append(k * 1_000_000)
                total += 1
            if k % 20 == 19:
                assert _spin_until(executor, lambda: recorder.received == total), \
                    (recorder.received, total)
        assert _spin_until(executor, lambda: recorder.received == total)
        counts = recorder.close()
    finally:
        recorder.close()
        executor.shutdown()
        recorder.destroy_node()
        graph.destroy_node()
    return published, counts


def test_recorder_records_every_topic_with_sim_stamps(ros_env, tmp_path):
    ctx = ros_env(60)
    side = rclpy.create_node('side_publisher', context=ctx, namespace='/arm1')
    extra = side.create_publisher(Float64, 'extra', 10)
    bag = tmp_path / 'bag'
    meta_json = json.dumps({'run_name': 'inproc', 'controller': 'pd', 'tau_max': [1, 2, 3]})
    try:
        published, counts = _record(
            ctx, bag, namespace='/arm1', extra=extra, overrides=[
                Parameter('topics', value=['joint_states', 'effort_command', 'reference',
                                           'reference_pose', 'tip_pose', 'reference_path',
                                           '/clock', 'diagnostics', 'extra']),
                Parameter('metadata_json', value=meta_json),
                Parameter('expected_topics', value=['joint_states', 'never_published'])])
    finally:
        side.destroy_node()
    data, custom = _read_bag(bag)
    assert set(data) == {'/arm1/joint_states', '/arm1/effort_command', '/arm1/reference',
                         '/arm1/reference_pose', '/arm1/tip_pose', '/arm1/reference_path',
                         '/clock', '/arm1/diagnostics', '/arm1/extra'}
    for topic, payloads in published.items():
        name = topic if topic.startswith('/') else '/arm1/' + topic
        assert len(data[name]) == len(payloads), topic
        assert counts[name] == len(payloads)
    assert len(data['/arm1/reference_path']) == 1
    assert len(data['/arm1/diagnostics']) == STEPS // 50
    step_stamps = [k * 1_000_000 for k in range(STEPS)]
    for topic in ('/clock', '/arm1/joint_states', '/arm1/reference', '/arm1/tip_pose'):
        assert [t for t, _ in data[topic]] == step_stamps, topic
    # the payload is the published message (raw CDR as received, decoded by rclpy)
    for topic in ('joint_states', 'reference', 'tip_pose', 'diagnostics'):
        recorded = data['/arm1/' + topic]
        kind = type(published[topic][0])
        assert [deserialize_message(p, kind) for _, p in recorded] == published[topic]
    assert [t for t, _ in data['/arm1/extra']] == published['extra']
    assert custom['run_name'] == 'inproc'
    assert custom['controller'] == 'pd'
    assert json.loads(custom['run_config'])['tau_max'] == [1, 2, 3]
    assert custom['missing_expected_topics'] == '/arm1/never_published'
    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert len(meta['relative_file_paths']) == 4  # 0.4 s of sim time, 0.1 s per file


def test_two_identical_runs_give_identical_bags(ros_env, tmp_path):
    ctx = ros_env(61)
    _record(ctx, tmp_path / 'a', steps=300)
    _record(ctx, tmp_path / 'b', steps=300)
    data_a, _ = _read_bag(tmp_path / 'a')
    data_b, _ = _read_bag(tmp_path / 'b')
    assert sum(len(v) for v in data_a.values()) == 1 + 300 * 6 + 300 // 50
    assert data_a == data_b
    meta = [yaml.safe_load((tmp_path / x / 'metadata.yaml').read_text())
            ['rosbag2_bagfile_information'] for x in 'ab']
    assert meta[0]['topics_with_message_count'] == meta[1]['topics_with_message_count']
    assert [f['message_count'] for f in meta[0]['files']] == \
        [f['message_count'] for f in meta[1]['files']]
