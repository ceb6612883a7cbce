"""
Read a recorded run from a rosbag2 bag into numpy arrays; pure (rosbags, no rclpy).

Topics are found by their last name component (``joint_states``, ``reference``, ...), so
a namespaced bag (``/arm1/joint_states``) reads the same; with several namespaces in one
bag pass ``namespace``.  Samples are matched by stamp (simulation time, integer ns):
the joint-space arrays hold the stamps present in both ``joint_states`` and
``reference``, the Cartesian arrays those in both ``tip_pose`` and ``reference_pose``.
"""

from dataclasses import dataclass, field
import json
from pathlib import Path

from davinci_experiments.bag_writer import jazzy_typestore
import numpy as np
from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2.errors import ReaderError
import yaml

NEEDED_TOPICS = ('joint_states', 'reference')
OPTIONAL_TOPICS = ('effort_command', 'tip_pose', 'reference_pose', 'diagnostics')


class BagReadError(ValueError):
    """A bag that cannot be analysed; the message names the bag and what is missing."""


@dataclass
class RunData:
    """
    One run read from a bag; times in s (stamp_ns * 1e-9), arrays of shape (N, n_joints).

    ``t``, ``q`` (rad, m), ``qd`` (rad/s, m/s), ``effort`` (effort applied, N·m, N),
    ``q_d``, ``qd_d``, ``qdd_d`` are aligned (stamps in both joint_states and reference).
    ``t_tip``, ``p_tip``, ``p_ref`` (M, 3) m, aligned, or None without tip topics.
    ``t_cmd``, ``effort_cmd``: the commanded efforts, or None.
    ``diagnostics``: last values per status name: {name: {'level', 'hardware_id',
    'message', 'values': {key: value}}}.
    """

    name: str
    bag: str
    joint_names: tuple
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    effort: np.ndarray
    q_d: np.ndarray
    qd_d: np.ndarray
    qdd_d: np.ndarray
    t_tip: np.ndarray = None
    p_tip: np.ndarray = None
    p_ref: np.ndarray = None
    t_cmd: np.ndarray = None
    effort_cmd: np.ndarray = None
    diagnostics: dict = field(default_factory=dict)
    custom_data: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)
    topic_counts: dict = field(default_factory=dict)


def read_custom_data(bag):
    """Return the custom_data dict of a bag's metadata.yaml ({} when absent)."""
    try:
        meta = yaml.safe_load((Path(bag) / 'metadata.yaml').read_text())
        return dict(meta['rosbag2_bagfile_information'].get('custom_data') or {})
    except (OSError, yaml.YAMLError, KeyError, TypeError, AttributeError):
        return {}


def run_config(custom_data):
    """Return the run configuration dict stored as custom_data ``run_config`` (JSON)."""
    text = custom_data.get('run_config')
    if not text:
        return {}
    try:
        config = json.loads(text)
    except json.JSONDecodeError:
        return {}
    return config if isinstance(config, dict) else {'value': config}


def _select_topics(bag, connections, namespace):
    by_leaf = {}
    for conn in connections:
        parts = conn.topic.strip('/').split('/')
        leaf, ns = parts[-1], '/' + '/'.join(parts[:-1])
        if namespace is not None and ns.rstrip('/') != ('/' + namespace.strip('/')).rstrip('/'):
            continue
        by_leaf.setdefault(leaf, {}).setdefault(conn.topic, []).append(conn)
    chosen = {}
    for leaf, topics in by_leaf.items():
        if len(topics) > 1:
            raise BagReadError(f'{bag}: several {leaf!r} topics {sorted(topics)}; choose one '
                               'with --namespace')
        chosen[leaf] = next(iter(topics.values()))
    return chosen


def _ns(stamp):
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def _rows(values, width):
    """Return a float row of length ``width`` (NaN-padded when a field is absent)."""
    row = np.full(width, np.nan)
    arr = np.asarray(values, dtype=float).ravel()
    row[:min(width, arr.size)] = arr[:width]
    return row


def read_run(bag, name=None, namespace=None):
    """Read bag directory ``bag`` into a RunData; raise BagReadError on a bad bag."""
    bag = Path(bag)
    if not bag.exists():
        raise BagReadError(f'{bag}: no such bag')
    if not (bag / 'metadata.yaml').exists():
        hint = ' (run davinci-bag-recover on it first)' if bag.is_dir() else ''
        raise BagReadError(f'{bag}: not a rosbag2 bag, metadata.yaml missing{hint}')
    custom = read_custom_data(bag)
    try:
        with AnyReader([bag], default_typestore=jazzy_typestore()) as reader:
            if not reader.message_count:
                raise BagReadError(f'{bag}: empty bag (0 messages)')
            topics = _select_topics(bag, reader.connections, namespace)
            missing = [t for t in NEEDED_TOPICS
                       if t not in topics or not sum(c.msgcount for c in topics[t])]
            if missing:
                raise BagReadError(f'{bag}: missing needed topics {missing} (has '
                                   f'{sorted(c.topic for c in reader.connections)})')
            streams = {leaf: [] for leaf in topics}
            leaf_of = {id(c): leaf for leaf, conns in topics.items() for c in conns}
            wanted = [c for conns in topics.values() for c in conns
                      if leaf_of[id(c)] in NEEDED_TOPICS + OPTIONAL_TOPICS]
            for conn, _, raw in reader.messages(connections=wanted):
                streams[leaf_of[id(conn)]].append(reader.deserialize(raw, conn.msgtype))
            counts = {leaf: sum(c.msgcount for c in conns) for leaf, conns in topics.items()}
    except (AnyReaderError, ReaderError, OSError) as err:
        raise BagReadError(f'{bag}: unreadable bag: {err}') from None
    return _assemble(bag, name or custom.get('run_name') or bag.name, streams, custom, counts)


def _assemble(bag, name, streams, custom, counts):
    states = {}
    for msg in streams['joint_states']:
        states[_ns(msg.header.stamp)] = msg
    refs = {}
    for msg in streams['reference']:
        if len(msg.points) == 1:
            refs[_ns(msg.header.stamp)] = msg
    stamps = sorted(set(states) & set(refs))
    if not stamps:
        raise BagReadError(f'{bag}: no joint_states stamp matches a reference stamp')
    first = states[stamps[0]]
    joints = tuple(first.name)
    n = len(joints) or len(first.position)

    def stack(getter):
        return np.array([_rows(getter(s), n) for s in stamps]).reshape(len(stamps), n)

    run = RunData(
        name=str(name), bag=str(bag), joint_names=joints,
        t=np.array(stamps, dtype=np.int64) * 1e-9,
        q=stack(lambda s: states[s].position), qd=stack(lambda s: states[s].velocity),
        effort=stack(lambda s: states[s].effort),
        q_d=stack(lambda s: refs[s].points[0].positions),
        qd_d=stack(lambda s: refs[s].points[0].velocities),
        qdd_d=stack(lambda s: refs[s].points[0].accelerations),
        custom_data=custom, config=run_config(custom), topic_counts=counts)
    tips = {_ns(m.header.stamp): m.pose.position for m in streams.get('tip_pose', ())}
    goals = {_ns(m.header.stamp): m.pose.position for m in streams.get('reference_pose', ())}
    both = sorted(set(tips) & set(goals))
    if both:
        run.t_tip = np.array(both, dtype=np.int64) * 1e-9
        run.p_tip = np.array([[tips[s].x, tips[s].y, tips[s].z] for s in both])
        run.p_ref = np.array([[goals[s].x, goals[s].y, goals[s].z] for s in both])
    cmds = streams.get('effort_command', ())
    if cmds:
        run.t_cmd = np.array([_ns(m.header.stamp) for m in cmds], dtype=np.int64) * 1e-9
        run.effort_cmd = np.array([_rows(m.effort, n) for m in cmds]).reshape(len(cmds), n)
    for msg in streams.get('diagnostics', ()):
        for status in msg.status:
            run.diagnostics[status.name] = {
                'level': int.from_bytes(bytes(status.level), 'little')
                if isinstance(status.level, (bytes, bytearray)) else int(status.level),
                'hardware_id': status.hardware_id, 'message': status.message,
                'values': {kv.key: kv.value for kv in status.values}}
    return run
