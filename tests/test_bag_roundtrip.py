"""Bag layout of the recorder: write/read round trips, roll boundaries and recovery."""

import os
from pathlib import Path
import shutil
import subprocess

from davinci_experiments.bag_writer import cdr_stamp_ns, jazzy_typestore, SegmentedBagWriter
from davinci_experiments.bag_writer import STAMP_HEADER, stamp_kind, STAMP_NONE, STAMP_TIME
from davinci_experiments.bag_writer import STREAM_QOS
from davinci_experiments.recover_cli import main as recover_main
from davinci_experiments.recover_cli import recover_bag, RecoverError
from davinci_experiments.synthetic_bags import MessageFactory, write_run_bag
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.highlevel import AnyReader
import yaml

MS = 1_000_000
ROOT = Path(__file__).resolve().parents[1]
RECOVER_EXE = ROOT / 'ros_ws/install/davinci_experiments/lib/davinci_experiments/' \
    'davinci-bag-recover'


def _signals(n):
    t = np.arange(n) * 1e-3
    q = np.stack([np.sin(t), np.cos(t), 0.1 + 0.01 * t], axis=1)
    return (np.arange(n, dtype=np.int64) * MS, q, 0.5 * q, 2.0 * q, q + 0.01)


def _metadata(bag):
    return yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())[
        'rosbag2_bagfile_information']


def _read_all(bag):
    """Return {topic: [(timestamp, raw bytes)]} of a bag read with AnyReader."""
    out = {}
    with AnyReader([Path(bag)], default_typestore=jazzy_typestore()) as reader:
        for conn, t, raw in reader.messages():
            out.setdefault(conn.topic, []).append((t, bytes(raw)))
    return out


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_round_trip_anyreader(tmp_path, storage):
    t_ns, q, qd, effort, q_d = _signals(2500)
    bag = write_run_bag(tmp_path / 'run', t_ns, q, qd, effort, q_d, p_tip=q, p_ref=q_d,
                        custom_data={'run_name': 'demo', 'run_config': '{"a": 1}'},
                        storage=storage, roll_period_ns=1000 * MS)
    meta = _metadata(bag)
    assert meta['version'] == 9
    assert meta['storage_identifier'] == storage
    suffix = '.mcap' if storage == 'mcap' else '.db3'
    assert meta['relative_file_paths'] == [f'run_{i}{suffix}' for i in range(3)]
    assert [f['message_count'] for f in meta['files']] == [6000 + 1, 6000, 3000]
    assert meta['custom_data'] == {'run_name': 'demo', 'run_config': '{"a": 1}'}
    counts = {t['topic_metadata']['name']: t['message_count']
              for t in meta['topics_with_message_count']}
    assert counts == {'/clock': 2500, '/joint_states': 2500, '/effort_command': 2500,
                      '/reference': 2500, '/diagnostics': 0, '/tip_pose': 2500,
                      '/reference_pose': 2500, '/reference_path': 1}
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles'][0]
           for t in meta['topics_with_message_count']}
    assert qos['/reference_path']['durability'] == 'transient_local'
    assert qos['/joint_states']['reliability'] == 'reliable'

    store = jazzy_typestore()
    with AnyReader([bag], default_typestore=store) as reader:
        assert reader.message_count == sum(counts.values())
        conn = next(c for c in reader.connections if c.topic == '/joint_states')
        stamps, positions = [], []
        for c, t, raw in reader.messages(connections=[conn]):
            msg = reader.deserialize(raw, c.msgtype)
            stamps.append(t)
            assert t == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            positions.append(msg.position)
    assert stamps == list(t_ns)
    np.testing.assert_array_equal(np.array(positions), q)


def test_round_trip_independent_mcap_reader(tmp_path):
    t_ns, q, qd, effort, q_d = _signals(1500)
    bag = write_run_bag(tmp_path / 'run', t_ns, q, qd, effort, q_d,
                        roll_period_ns=500 * MS)
    files = _metadata(bag)['relative_file_paths']
    assert len(files) == 3
    times, velocities, refs = [], [], []
    for name in files:
        with open(bag / name, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == 'ros2'
            for schema, channel, message, msg in reader.iter_decoded_messages(
                    topics=['/joint_states', '/reference']):
                if channel.topic == '/joint_states':
                    assert schema.name == 'sensor_msgs/msg/JointState'
                    times.append(message.log_time)
                    velocities.append(list(msg.velocity))
                    assert list(msg.name) == ['yaw', 'pitch', 'insertion']
                else:
                    refs.append(list(msg.points[0].positions))
    assert times == list(t_ns)
    np.testing.assert_array_equal(np.array(velocities), qd)
    np.testing.assert_array_equal(np.array(refs), q_d)


def test_segments_split_at_multiples_of_the_roll_period(tmp_path):
    t_ns, q, qd, effort, q_d = _signals(3100)
    bag = write_run_bag(tmp_path / 'split', t_ns, q, qd, effort, q_d, roll_period_ns=1000 * MS)
    for i, name in enumerate(_metadata(bag)['relative_file_paths']):
        with AnyReader([bag / name]) as reader:
            stamps = [t for _, t, _ in reader.messages()]
        assert min(stamps) >= i * 1000 * MS
        assert max(stamps) < (i + 1) * 1000 * MS
    assert not [p for p in bag.iterdir() if p.is_dir()]


def test_stamp_extraction_matches_message_fields():
    f = MessageFactory()
    store = jazzy_typestore()
    assert stamp_kind('sensor_msgs/msg/JointState', store) == STAMP_HEADER
    assert stamp_kind('nav_msgs/msg/Path', store) == STAMP_HEADER
    assert stamp_kind('rosgraph_msgs/msg/Clock', store) == STAMP_TIME
    assert stamp_kind('std_msgs/msg/Float64', store) == STAMP_NONE
    for t in (0, 1, 999_999_999, 1_000_000_000, 123 * 10**9 + 456):
        assert cdr_stamp_ns(f.serialize(f.joint_state(t, [1.0], [2.0], [3.0]))) == t
        assert cdr_stamp_ns(f.serialize(f.clock(t))) == t


def _killed_bag(path, n_closed_steps, n_open_steps):
    """Write segments like the recorder and abandon the last one as a SIGKILL would."""
    f = MessageFactory()
    writer = SegmentedBagWriter(path, roll_period_ns=1000 * MS, custom_data={'run_name': 'k'})
    writer.open()
    js = writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [STREAM_QOS])
    step = 100_000  # 10 kHz: a 1 s segment holds more than one 1 MiB MCAP chunk
    for k in range(n_closed_steps + n_open_steps):
        t = k * step
        writer.write(js, t, f.serialize(f.joint_state(t, [k, 0, 0], [0, 0, 0], [0, 0, 0])))
    writer.abandon()  # what the OS had when the process died
    return step


def test_recover_after_kill_keeps_closed_segments_and_complete_chunks(tmp_path):
    bag = tmp_path / 'killed'
    step = _killed_bag(bag, 20000, 9000)
    staged = bag / 'killed_2' / 'killed_2.mcap'
    assert staged.exists() and staged.stat().st_size > 2**20
    with open(staged, 'r+b') as stream:  # the last record only partly written
        stream.truncate(staged.stat().st_size - 1000)
    assert len(_metadata(bag)['relative_file_paths']) == 2  # readable before recovery
    logs = []
    meta = recover_bag(bag, log=logs.append)['rosbag2_bagfile_information']
    assert any('salvaged' in line for line in logs)
    assert meta['relative_file_paths'] == ['killed_0.mcap', 'killed_1.mcap', 'killed_2.mcap']
    assert meta['custom_data'] == {'run_name': 'k'}
    stamps = [t for t, _ in _read_all(bag)['/joint_states']]
    assert stamps[:20000] == [k * step for k in range(20000)]
    salvaged = stamps[20000:]
    assert 0 < len(salvaged) < 9000
    assert salvaged == [k * step for k in range(20000, 20000 + len(salvaged))]
    assert meta['message_count'] == len(stamps)
    again = recover_bag(bag, log=logs.append)['rosbag2_bagfile_information']
    assert again['message_count'] == meta['message_count']


def test_recover_damaged_closed_file_and_cli(tmp_path):
    bag = tmp_path / 'damaged'
    _killed_bag(bag, 25000, 10)
    closed = bag / 'damaged_1.mcap'
    size = closed.stat().st_size
    with open(closed, 'r+b') as stream:
        stream.truncate(size - 200)  # footer and summary lost
    env = dict(os.environ)
    proc = subprocess.run([str(RECOVER_EXE), str(bag)], capture_output=True, text=True,
                          env=env, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert 'damaged' in proc.stdout
    assert (bag / 'damaged_1.mcap.damaged').exists()
    data = _read_all(bag)['/joint_states']
    assert len(data) >= 20000  # segment 0 whole, segment 1 up to its last complete chunk
    assert [t for t, _ in data[:10000]] == [k * 100_000 for k in range(10000)]


def test_recover_sqlite3_drops_uncommitted_segment(tmp_path):
    f = MessageFactory()
    bag = tmp_path / 'sq'
    writer = SegmentedBagWriter(bag, storage='sqlite3', roll_period_ns=1000 * MS)
    writer.open()
    js = writer.add_topic('/joint_states', 'sensor_msgs/msg/JointState', [STREAM_QOS])
    for k in range(2500):
        writer.write(js, k * MS, f.serialize(f.joint_state(k * MS, [k], [0], [0])))
    writer.abandon()
    # SIGKILL: the open sqlite3 transaction of segment 2 is never committed.
    meta = recover_bag(bag, log=lambda _: None)['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == ['sq_0.db3', 'sq_1.db3']
    stamps = [t for t, _ in _read_all(bag)['/joint_states']]
    assert stamps == [k * MS for k in range(2000)]


def test_recover_errors(tmp_path, capsys):
    assert recover_main([str(tmp_path / 'nope')]) == 2
    assert 'not a bag directory' in capsys.readouterr().err
    (tmp_path / 'emptydir').mkdir()
    with pytest.raises(RecoverError, match='no readable storage file'):
        recover_bag(tmp_path / 'emptydir', log=lambda _: None)


def test_writer_refuses_existing_bag(tmp_path):
    (tmp_path / 'exists').mkdir()
    writer = SegmentedBagWriter(tmp_path / 'exists')
    with pytest.raises(Exception, match='exists already'):
        writer.open()
    shutil.rmtree(tmp_path / 'exists')
