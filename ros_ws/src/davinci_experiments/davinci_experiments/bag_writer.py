"""
Write rosbag2 bags (version 9) as a sequence of closed storage files; pure, no rclpy.

Bag layout written by :class:`SegmentedBagWriter` (see docs/recording.md)::

    BAG/
      metadata.yaml          rewritten after every closed segment, final on close
      recording_info.json    storage, roll period and custom data, written at open
      BAG_0.mcap             closed segments, each a complete MCAP (or .db3) file
      BAG_1.mcap
      BAG_2/BAG_2.mcap       the segment being written (staging directory)

A segment is a complete rosbags ``Writer`` bag in a staging directory ``BAG/BAG_<i>/``.
When the roll clock (simulation time) crosses the next multiple of ``roll_period_ns``
the segment is closed, its storage file is moved up into ``BAG/`` and ``metadata.yaml``
is rewritten to list every closed file.  A SIGKILL therefore loses only the segment
being written: at most one roll period of simulation time.  ``recover_bag`` in
``recover_cli`` rebuilds ``metadata.yaml`` from whatever reached the disk.
"""

from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import shutil
import struct
import threading

from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness
from rosbags.interfaces import QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import dump_qos_v9
from rosbags.typesys import get_typestore, Stores
import yaml

BAG_VERSION = 9
INFO_FILE = 'recording_info.json'
STORAGE_PLUGINS = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
STORAGE_SUFFIXES = {'mcap': '.mcap', 'sqlite3': '.db3'}
NS_PER_S = 1_000_000_000

# Stamp kinds: where the recorder finds the bag timestamp of a message.
STAMP_HEADER = 'header'   # std_msgs/Header first: header.stamp (sim time)
STAMP_TIME = 'time'       # builtin_interfaces/Time first (rosgraph_msgs/Clock)
STAMP_NONE = 'none'       # unstamped: the latest /clock time

_STAMP_LE = struct.Struct('<iI')
_STAMP_BE = struct.Struct('>iI')


def make_qos(depth, durability='volatile', reliability='reliable'):
    """Return a rosbags ``Qos`` (keep last, ``depth`` samples) for bag metadata."""
    zero = QosTime(0, 0)
    return Qos(
        history=QosHistory.KEEP_LAST, depth=int(depth),
        reliability=QosReliability[reliability.upper()],
        durability=QosDurability[durability.upper()],
        deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the graph: relative name, ROS 2 type and offered QoS (docs/interfaces.md)."""

    name: str
    msgtype: str
    qos: Qos


STREAM_QOS = make_qos(100)
LATCHED_QOS = make_qos(1, durability='transient_local')
DIAGNOSTICS_QOS = make_qos(10)

GRAPH_TOPICS = (
    TopicSpec('joint_states', 'sensor_msgs/msg/JointState', STREAM_QOS),
    TopicSpec('effort_command', 'sensor_msgs/msg/JointState', STREAM_QOS),
    TopicSpec('reference', 'trajectory_msgs/msg/JointTrajectory', STREAM_QOS),
    TopicSpec('reference_pose', 'geometry_msgs/msg/PoseStamped', STREAM_QOS),
    TopicSpec('tip_pose', 'geometry_msgs/msg/PoseStamped', STREAM_QOS),
    TopicSpec('reference_path', 'nav_msgs/msg/Path', LATCHED_QOS),
    TopicSpec('/clock', 'rosgraph_msgs/msg/Clock', STREAM_QOS),
    TopicSpec('diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', DIAGNOSTICS_QOS),
)
GRAPH_TOPIC_NAMES = tuple(spec.name for spec in GRAPH_TOPICS)


def graph_topic_spec(name):
    """Return the TopicSpec whose relative name is the last part of ``name``, or None."""
    for spec in GRAPH_TOPICS:
        if name == spec.name or name.rstrip('/').split('/')[-1] == spec.name.lstrip('/'):
            return spec
    return None


_TYPESTORE = None


def jazzy_typestore():
    """Return the (cached) rosbags typestore of ROS 2 Jazzy."""
    global _TYPESTORE
    if _TYPESTORE is None:
        _TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
    return _TYPESTORE


def stamp_kind(msgtype, typestore=None):
    """Return STAMP_HEADER, STAMP_TIME or STAMP_NONE for a ROS 2 message type name."""
    store = typestore or jazzy_typestore()
    fields = store.fielddefs[msgtype][1]
    if not fields:
        return STAMP_NONE
    _, (_, sub) = fields[0]
    if sub == 'std_msgs/msg/Header':
        return STAMP_HEADER
    if sub == 'builtin_interfaces/msg/Time':
        return STAMP_TIME
    return STAMP_NONE


def cdr_stamp_ns(data):
    """
    Return the leading builtin_interfaces/Time of a CDR message as integer nanoseconds.

    Valid for STAMP_HEADER and STAMP_TIME types: the stamp (int32 sec, uint32 nanosec)
    directly follows the 4-byte encapsulation header.
    """
    sec, nsec = (_STAMP_LE if data[1] else _STAMP_BE).unpack_from(data, 4)
    return sec * NS_PER_S + nsec


@dataclass
class TopicRecord:
    """A topic of a bag: full name, type, offered QoS profiles, type hash and message count."""

    name: str
    msgtype: str
    qos: tuple = ()
    digest: str = ''
    count: int = 0


@dataclass
class FileRecord:
    """One storage file of a bag: file name, first stamp, duration (ns) and message count."""

    path: str
    start_ns: int
    duration_ns: int
    count: int
    topic_counts: dict = field(default_factory=dict)


def bag_metadata(storage, files, topics, custom_data=None):
    """
    Return the rosbag2 metadata.yaml dictionary (version 9) of a multi-file bag.

    ``files`` is a list of FileRecord in order, ``topics`` a list of TopicRecord whose
    ``count`` is the total over all files, ``custom_data`` a str -> str dict.
    """
    nonempty = [f for f in files if f.count]
    if nonempty:
        start = min(f.start_ns for f in nonempty)
        end = max(f.start_ns + f.duration_ns for f in nonempty)
    else:
        start = end = 0
    info = {
        'version': BAG_VERSION,
        'storage_identifier': storage,
        'duration': {'nanoseconds': end - start},
        'starting_time': {'nanoseconds_since_epoch': start},
        'message_count': sum(f.count for f in files),
        'topics_with_message_count': [
            {
                'topic_metadata': {
                    'name': t.name,
                    'type': t.msgtype,
                    'serialization_format': 'cdr',
                    'offered_qos_profiles': dump_qos_v9(list(t.qos)),
                    'type_description_hash': t.digest,
                },
                'message_count': t.count,
            }
            for t in topics
        ],
        'compression_format': '',
        'compression_mode': '',
        'relative_file_paths': [f.path for f in files],
        'files': [
            {
                'path': f.path,
                'starting_time': {'nanoseconds_since_epoch': f.start_ns},
                'duration': {'nanoseconds': f.duration_ns},
                'message_count': f.count,
            }
            for f in files
        ],
        'custom_data': dict(custom_data) if custom_data else None,
        'ros_distro': 'jazzy',
    }
    return {'rosbag2_bagfile_information': info}


def write_metadata(bag_path, metadata):
    """Write ``metadata.yaml`` of ``bag_path`` atomically (temporary file + rename)."""
    path = Path(bag_path) / 'metadata.yaml'
    tmp = path.with_suffix('.yaml.tmp')
    dumper = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)  # libyaml: ~10x faster
    tmp.write_text(yaml.dump(metadata, Dumper=dumper, sort_keys=False,
                             default_flow_style=False), encoding='utf8')
    os.replace(tmp, path)


def write_info(bag_path, storage, roll_period_ns, custom_data):
    """Write ``recording_info.json`` (what recovery needs before any segment is closed)."""
    info = {'format': 'davinci segmented rosbag2', 'storage': storage,
            'roll_period_ns': int(roll_period_ns), 'custom_data': dict(custom_data or {})}
    path = Path(bag_path) / INFO_FILE
    tmp = path.with_suffix('.json.tmp')
    tmp.write_text(json.dumps(info, indent=2, sort_keys=True) + '\n', encoding='utf8')
    os.replace(tmp, path)


def segment_name(bag_path, index):
    """Return the stem ``<bag>_<index>`` of segment ``index`` of ``bag_path``."""
    return f'{Path(bag_path).name}_{index}'


class BagWriteError(RuntimeError):
    """Raised when a bag cannot be created or a segment cannot be closed."""


class SegmentedBagWriter:
    """
    Write a rosbag2 bag as closed storage files of ``roll_period_ns`` simulated time each.

    Use ``open()``, ``add_topic()``, ``write()`` (cheap: one storage record), ``close()``.
    Closing an MCAP segment (summary, file move, metadata.yaml) runs on one background
    thread so that the caller's write path does not wait for it; ``close()`` waits for all
    of them.  sqlite3 segments (connections bound to their thread) close inline.
    Not thread safe: call ``add_topic``/``write``/``close`` from one thread.
    """

    def __init__(self, path, *, storage='mcap', roll_period_ns=2 * NS_PER_S,
                 custom_data=None, typestore=None, background=True):
        """Configure a bag at directory ``path`` (must not exist); ``roll_period_ns`` > 0."""
        if storage not in STORAGE_PLUGINS:
            raise BagWriteError(f'storage must be one of {sorted(STORAGE_PLUGINS)}, '
                                f'got {storage!r}')
        if int(roll_period_ns) <= 0:
            raise BagWriteError(f'roll period must be positive, got {roll_period_ns} ns')
        self.path = Path(path)
        self.storage = storage
        self.roll_period_ns = int(roll_period_ns)
        self.custom_data = {str(k): str(v) for k, v in (custom_data or {}).items()}
        self.typestore = typestore or jazzy_typestore()
        self.topics = []
        self.files = []
        self._msgdefs = {}
        self._writer = None
        self._segment_index = -1
        self._segment_end = -1
        self._conns = []
        # sqlite3 connections are bound to their thread: sqlite3 segments close inline.
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix='bag-segment') \
            if background and storage == 'mcap' else None
        self._pending = []
        self._lock = threading.Lock()
        self._error = None
        self._opened = False
        self._closed = False

    # -- set-up -----------------------------------------------------------------------

    def open(self):  # noqa: A003 (the rosbags Writer API)
        """Create the bag directory and its recording_info.json."""
        if self.path.exists():
            raise BagWriteError(f'bag {self.path} exists already; choose another output_dir')
        self.path.mkdir(parents=True)
        write_info(self.path, self.storage, self.roll_period_ns, self.custom_data)
        self._opened = True

    def set_custom_data(self, key, value):
        """Set one custom_data entry (str) of the final metadata.yaml."""
        self.custom_data[str(key)] = str(value)

    def add_topic(self, name, msgtype, qos=()):
        """Register a topic (full name, ROS 2 type, offered Qos list); return its index."""
        if msgtype not in self.typestore.fielddefs:
            raise BagWriteError(f'message type {msgtype!r} of topic {name!r} is unknown to '
                                'the rosbags typestore')
        if msgtype not in self._msgdefs:
            msgdef, _ = self.typestore.generate_msgdef(msgtype, ros_version=2)
            self._msgdefs[msgtype] = (msgdef, self.typestore.hash_rihs01(msgtype))
        with self._lock:
            record = TopicRecord(name, msgtype, tuple(qos), self._msgdefs[msgtype][1])
            self.topics.append(record)
        if self._writer is not None:
            self._conns.append(self._add_connection(self._writer, record))
        return len(self.topics) - 1

    # -- write path -------------------------------------------------------------------

    def write(self, index, timestamp_ns, data, clock_ns=None):
        """
        Write raw CDR ``data`` of topic ``index`` with bag timestamp ``timestamp_ns``.

        The roll decision uses ``clock_ns`` (simulation time) when given, else the
        timestamp: once it reaches the end of the current segment a new one starts.
        """
        roll_t = timestamp_ns if clock_ns is None else clock_ns
        if roll_t >= self._segment_end:
            self._roll(roll_t)
        self._writer.write(self._conns[index], timestamp_ns, data)

    def _add_connection(self, writer, record):
        msgdef, digest = self._msgdefs[record.msgtype]
        return writer.add_connection(record.name, record.msgtype, msgdef=msgdef, rihs01=digest,
                                     serialization_format='cdr',
                                     offered_qos_profiles=list(record.qos))

    def _roll(self, roll_t):
        if self._error is not None:
            raise BagWriteError(f'closing a segment of {self.path} failed: {self._error}')
        if self._writer is not None:
            self._submit(self._writer, self._segment_index)
        self._segment_index += 1
        self._segment_end = (max(roll_t, 0) // self.roll_period_ns + 1) * self.roll_period_ns
        self._writer = self._new_segment(self._segment_index)

    def _new_segment(self, index):
        if not self._opened:
            raise BagWriteError('SegmentedBagWriter.open() was not called')
        writer = Writer(self.path / segment_name(self.path, index), version=BAG_VERSION,
                        storage_plugin=STORAGE_PLUGINS[self.storage])
        for key, value in self.custom_data.items():
            writer.set_custom_data(key, value)
        writer.open()
        self._conns = [self._add_connection(writer, record) for record in self.topics]
        return writer

    def _submit(self, writer, index):
        if self._pool is None:
            self._finish_segment(writer, index)
        else:
            self._pending = [f for f in self._pending if not f.done()]
            self._pending.append(self._pool.submit(self._finish_segment, writer, index))

    def _finish_segment(self, writer, index):
        """Close segment ``index``, move its storage file into the bag, rewrite metadata."""
        try:
            counts = dict(writer.counts)
            start, end = writer.min_timestamp, writer.max_timestamp
            writer.close()
            stem = segment_name(self.path, index)
            staged = self.path / stem
            name = stem + STORAGE_SUFFIXES[self.storage]
            os.replace(staged / name, self.path / name)
            shutil.rmtree(staged)
            total = sum(counts.values())
            topic_counts = {cid - 1: n for cid, n in counts.items() if n}
            record = FileRecord(name, start if total else 0, end - start if total else 0,
                                total, topic_counts)
            with self._lock:
                self.files.append(record)
                for tindex, n in topic_counts.items():
                    self.topics[tindex].count += n
                metadata = bag_metadata(self.storage, self.files, self.topics, self.custom_data)
            write_metadata(self.path, metadata)
        except Exception as err:  # reported by the next write or close
            self._error = err
            raise

    # -- close ------------------------------------------------------------------------

    @property
    def message_count(self):
        """Return the number of messages written so far (closed and current segments)."""
        with self._lock:
            closed = sum(f.count for f in self.files)
        current = sum(self._writer.counts.values()) if self._writer is not None else 0
        return closed + current

    def close(self):
        """Close the current segment, wait for all segment closes, write final metadata."""
        if self._closed:
            return
        self._closed = True
        if self._writer is None and self._opened:
            self._segment_index += 1
            self._writer = self._new_segment(self._segment_index)  # an empty, valid bag
        if self._writer is not None:
            self._submit(self._writer, self._segment_index)
            self._writer = None
        if self._pool is not None:
            self._pool.shutdown(wait=True)
        for future in self._pending:
            if future.exception() is not None:
                raise BagWriteError(f'closing a segment of {self.path} failed: '
                                    f'{future.exception()}')
        if self._error is not None:
            raise BagWriteError(f'closing a segment of {self.path} failed: {self._error}')
        with self._lock:
            write_metadata(self.path, bag_metadata(self.storage, self.files, self.topics,
                                                   self.custom_data))

    def abandon(self):
        """
        Stop without closing the current segment, leaving what a SIGKILL would leave.

        Pending segment closes finish; the current segment's bytes already handed to its
        file are flushed to the OS and the file stays in its staging directory, as after
        a kill.  For crash tests and benchmarks of recovery.
        """
        self._closed = True
        if self._pool is not None:
            self._pool.shutdown(wait=True)
        storage = self._writer.storage if self._writer is not None else None
        bio = getattr(storage, 'bio', None)
        if bio is not None:
            bio.flush()
        self._writer = None

    def __enter__(self):
        """Open the bag."""
        self.open()
        return self

    def __exit__(self, exc_type, exc, tb):
        """Close the bag (also after an exception, keeping what was written)."""
        self.close()
        return False
