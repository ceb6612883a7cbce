"""
Record topics of the graph into a rosbag2 bag (MCAP or sqlite3) from raw CDR.

Every subscription is ``raw=True``: the serialized bytes go to the bag unchanged.  The
bag timestamp of a message is its simulation time, so two identical lockstep runs give
the same messages, stamps and payload bytes:

* stamped messages (std_msgs/Header first): ``header.stamp``;
* ``/clock``: the clock value;
* unstamped messages: the latest ``/clock`` time received (0 before the first).

The bag is written as closed segments of ``roll_period_s`` simulated seconds
(``bag_writer.SegmentedBagWriter``), so a SIGKILL loses at most the segment being
written; ``davinci-bag-recover BAG`` rebuilds metadata.yaml afterwards.  SIGINT and
SIGTERM drain what is queued, close the bag and exit 0.
"""

from dataclasses import dataclass
import datetime
import importlib
import json
import signal
import sys
import threading
import time

from davinci_experiments.bag_writer import BagWriteError, cdr_stamp_ns, GRAPH_TOPIC_NAMES
from davinci_experiments.bag_writer import graph_topic_spec, make_qos, NS_PER_S
from davinci_experiments.bag_writer import SegmentedBagWriter, STAMP_HEADER, STAMP_NONE
from davinci_experiments.bag_writer import stamp_kind, STAMP_TIME, STORAGE_PLUGINS
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
import rclpy
from rclpy.exceptions import ParameterUninitializedException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions

NODE_NAME = 'recorder_node'


@dataclass(frozen=True)
class RecorderConfig:
    """Recorder parameters, read once at start-up."""

    output_dir: str
    storage: str
    topics: tuple
    roll_period_s: float
    metadata_json: str
    expected_topics: tuple
    queue_depth: int
    discovery_period_s: float
    drain_timeout_s: float


def _descriptor(description, ptype):
    return ParameterDescriptor(description=description, type=ptype, read_only=True)


PARAMETERS = (
    ('output_dir', '', _descriptor(
        'bag directory to create (must not exist); empty: rosbag2_<date>-<time> in the cwd',
        ParameterType.PARAMETER_STRING)),
    ('storage', 'mcap', _descriptor('storage plugin: mcap or sqlite3',
                                    ParameterType.PARAMETER_STRING)),
    ('topics', list(GRAPH_TOPIC_NAMES), _descriptor(
        'topics to record (relative names resolve in the node namespace)',
        ParameterType.PARAMETER_STRING_ARRAY)),
    ('roll_period_s', 2.0, _descriptor(
        'simulated seconds per storage file; a SIGKILL loses at most this much',
        ParameterType.PARAMETER_DOUBLE)),
    ('metadata_json', '', _descriptor(
        'run configuration (JSON object) stored as bag custom_data; its run_name key, if '
        'any, also becomes custom_data run_name', ParameterType.PARAMETER_STRING)),
    ('expected_topics', Parameter.Type.STRING_ARRAY, _descriptor(
        'topics that must carry messages: recorded too, reported when they have publishers, '
        'listed as custom_data missing_expected_topics if they got none',
        ParameterType.PARAMETER_STRING_ARRAY)),
    ('queue_depth', 10000, _descriptor(
        'subscription history depth (absorbs bursts; QoS stays compatible)',
        ParameterType.PARAMETER_INTEGER)),
    ('discovery_period_s', 0.5, _descriptor(
        'wall seconds between graph look-ups for topics of unknown type',
        ParameterType.PARAMETER_DOUBLE)),
    ('drain_timeout_s', 2.0, _descriptor(
        'on SIGINT/SIGTERM, wall seconds at most to take queued messages before closing',
        ParameterType.PARAMETER_DOUBLE)),
)


class ConfigError(ValueError):
    """An invalid recorder parameter."""


def parse_custom_data(metadata_json):
    """Return the bag custom_data (str -> str) for a ``metadata_json`` parameter string."""
    if not metadata_json.strip():
        return {}
    try:
        config = json.loads(metadata_json)
    except json.JSONDecodeError as err:
        raise ConfigError(f'metadata_json is not valid JSON: {err}') from None
    custom = {'run_config': json.dumps(config, sort_keys=True)}
    if isinstance(config, dict):
        for key in ('run_name', 'controller'):
            if key in config:
                custom[key] = str(config[key])
    return custom


def _message_class(msgtype):
    package, kind, name = msgtype.split('/')
    return getattr(importlib.import_module(f'{package}.{kind}'), name)


def _rclpy_qos(spec_qos, depth):
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(depth, spec_qos.depth),
        reliability=ReliabilityPolicy.RELIABLE if spec_qos.reliability.name == 'RELIABLE'
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL
        if spec_qos.durability.name == 'TRANSIENT_LOCAL' else DurabilityPolicy.VOLATILE)


class RecorderNode(Node):
    """Subscribe raw to the configured topics and write them to a segmented rosbag2 bag."""

    def __init__(self, **kwargs):
        """Declare and read parameters, open the bag and subscribe to the known topics."""
        super().__init__(NODE_NAME, **kwargs)
        self.declare_parameters('', PARAMETERS)
        try:
            self.config = self._read_config()
            custom = parse_custom_data(self.config.metadata_json)
        except ConfigError:
            self.destroy_node()
            raise
        self.writer = SegmentedBagWriter(
            self.config.output_dir, storage=self.config.storage,
            roll_period_ns=int(round(self.config.roll_period_s * NS_PER_S)),
            custom_data=custom)
        try:
            self.writer.open()
        except BagWriteError:
            self.destroy_node()
            raise
        self.received = 0
        self.clock_ns = None
        self.counts = {}
        self._raw_subs = []
        self._pending = []      # (requested name, resolved name) of unknown type
        self._expected_reported = False
        self._closed = False
        requested = list(dict.fromkeys(self.config.topics + self.config.expected_topics))
        for name in requested:
            spec = graph_topic_spec(name)
            resolved = self.resolve_topic_name(name)
            if spec is not None:
                self._subscribe(resolved, spec.msgtype, spec.qos)
            else:
                self._pending.append((name, resolved))
        self._discover()
        self._timer = self.create_timer(self.config.discovery_period_s, self._discover)
        self.get_logger().info(
            f'recording {len(self._raw_subs)} topics to {self.config.output_dir} '
            f'({self.config.storage}, roll every {self.config.roll_period_s} s sim time)'
            + (f'; waiting for the type of {[r for _, r in self._pending]}'
               if self._pending else ''))

    def _read_config(self):
        get = self.get_parameter
        storage = get('storage').value
        if storage not in STORAGE_PLUGINS:
            raise ConfigError(f'storage must be one of {sorted(STORAGE_PLUGINS)}, '
                              f'got {storage!r}')
        roll = float(get('roll_period_s').value)
        if not roll > 0.0:
            raise ConfigError(f'roll_period_s must be > 0, got {roll}')
        output_dir = get('output_dir').value or datetime.datetime.now().strftime(
            'rosbag2_%Y_%m_%d-%H_%M_%S')
        topics = tuple(get('topics').value or ())
        if not topics:
            raise ConfigError('topics is empty: nothing to record')
        return RecorderConfig(
            output_dir=output_dir, storage=storage, topics=topics, roll_period_s=roll,
            metadata_json=get('metadata_json').value,
            expected_topics=self._optional_list('expected_topics'),
            queue_depth=int(get('queue_depth').value),
            discovery_period_s=float(get('discovery_period_s').value),
            drain_timeout_s=float(get('drain_timeout_s').value))

    def _optional_list(self, name):
        """Return a string-array parameter declared without default as a tuple."""
        try:
            value = self.get_parameter(name).value
        except ParameterUninitializedException:
            return ()
        return tuple(t for t in (value or ()) if t)

    def _subscribe(self, resolved, msgtype, qos):
        try:
            index = self.writer.add_topic(resolved, msgtype, [qos])
            kind = stamp_kind(msgtype)
        except BagWriteError as err:
            self.get_logger().error(f'not recording {resolved}: {err}')
            return
        self.counts[resolved] = 0
        callback = self._make_callback(index, resolved, kind)
        sub = self.create_subscription(_message_class(msgtype), resolved, callback,
                                       _rclpy_qos(qos, self.config.queue_depth), raw=True)
        self._raw_subs.append(sub)

    def _make_callback(self, index, topic, kind):
        write = self.writer.write
        counts = self.counts

        if kind == STAMP_TIME:
            def on_clock(data):
                t_ns = cdr_stamp_ns(data)
                self.clock_ns = t_ns
                self.received += 1
                counts[topic] += 1
                write(index, t_ns, data, t_ns)
            return on_clock
        if kind == STAMP_HEADER:
            def on_stamped(data):
                self.received += 1
                counts[topic] += 1
                write(index, cdr_stamp_ns(data), data, self.clock_ns)
            return on_stamped
        assert kind == STAMP_NONE

        def on_unstamped(data):
            self.received += 1
            counts[topic] += 1
            t_ns = self.clock_ns or 0
            write(index, t_ns, data, t_ns)
        return on_unstamped

    def _discover(self):
        """Subscribe to pending topics once their type is known; report expected topics."""
        if self._pending:
            types = dict(self.get_topic_names_and_types())
            still = []
            for name, resolved in self._pending:
                found = types.get(resolved)
                if found:
                    if len(found) > 1:
                        self.get_logger().warning(f'{resolved} has several types {found}; '
                                                  f'recording {found[0]}')
                    self._subscribe(resolved, found[0], make_qos(100))
                    self.get_logger().info(f'recording {resolved} ({found[0]})')
                else:
                    still.append((name, resolved))
            self._pending = still
        if self.config.expected_topics and not self._expected_reported:
            names = [self.resolve_topic_name(t) for t in self.config.expected_topics]
            if all(self.count_publishers(n) > 0 for n in names):
                self._expected_reported = True
                self.get_logger().info(f'all expected topics have publishers: {names}')

    def drain(self, executor):
        """Take queued messages until none arrived for 0.2 s (at most drain_timeout_s)."""
        deadline = time.monotonic() + self.config.drain_timeout_s
        last, idle_since = self.received, time.monotonic()
        while time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
            if self.received != last:
                last, idle_since = self.received, time.monotonic()
            elif time.monotonic() - idle_since > 0.2:
                break

    def close(self):
        """Close the bag (final metadata.yaml); return per-topic message counts."""
        if self._closed:
            return dict(self.counts)
        self._closed = True
        missing = [self.resolve_topic_name(t) for t in self.config.expected_topics
                   if self.counts.get(self.resolve_topic_name(t), 0) == 0]
        if missing:
            self.writer.set_custom_data('missing_expected_topics', ','.join(missing))
            self.get_logger().warning(f'expected topics without messages: {missing}')
        self.writer.close()
        self.get_logger().info(f'bag {self.config.output_dir} closed: {self.received} '
                               f'messages {self.counts}')
        return dict(self.counts)


def main(args=None):
    """Run the recorder until SIGINT or SIGTERM; close the bag and return exit code 0."""
    stop = threading.Event()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    previous = {sig: signal.signal(sig, lambda *_: stop.set())
                for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    executor = None
    code = 0
    try:
        try:
            node = RecorderNode()
        except (ConfigError, BagWriteError) as err:
            print(f'recorder_node: {err}', file=sys.stderr)
            return 2
        executor = EventsExecutor()
        executor.add_node(node)
        # EventsExecutor.spin() does not return here; spin_once in a loop does.
        while not stop.is_set():
            executor.spin_once(timeout_sec=0.1)
        node.drain(executor)
    finally:
        if node is not None:
            try:
                node.close()
            except BagWriteError as err:
                print(f'recorder_node: {err}', file=sys.stderr)
                code = 1
        if executor is not None:
            executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
    return code


if __name__ == '__main__':
    sys.exit(main())
