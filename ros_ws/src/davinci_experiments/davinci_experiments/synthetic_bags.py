"""
Write synthetic run bags (the graph's topics from arrays) for tests and examples; pure.

Messages are serialized with the rosbags Jazzy typestore (``serialize_cdr``, numpy arrays
for float64[] fields) and written with :class:`SegmentedBagWriter`, i.e. exactly the
layout the recorder produces.
"""

from davinci_experiments.bag_writer import DIAGNOSTICS_QOS, jazzy_typestore, LATCHED_QOS
from davinci_experiments.bag_writer import NS_PER_S, SegmentedBagWriter, STREAM_QOS
import numpy as np

JOINT_NAMES = ('yaw', 'pitch', 'insertion')


class MessageFactory:
    """Build and serialize the graph's messages with the rosbags typestore."""

    def __init__(self, typestore=None):
        """Bind the message classes of ``typestore`` (default ROS 2 Jazzy)."""
        self.store = typestore or jazzy_typestore()
        t = self.store.types
        self._time = t['builtin_interfaces/msg/Time']
        self._duration = t['builtin_interfaces/msg/Duration']
        self._header = t['std_msgs/msg/Header']
        self._js = t['sensor_msgs/msg/JointState']
        self._traj = t['trajectory_msgs/msg/JointTrajectory']
        self._point = t['trajectory_msgs/msg/JointTrajectoryPoint']
        self._pose_stamped = t['geometry_msgs/msg/PoseStamped']
        self._pose = t['geometry_msgs/msg/Pose']
        self._point3 = t['geometry_msgs/msg/Point']
        self._quat = t['geometry_msgs/msg/Quaternion']
        self._clock = t['rosgraph_msgs/msg/Clock']
        self._diag_array = t['diagnostic_msgs/msg/DiagnosticArray']
        self._diag = t['diagnostic_msgs/msg/DiagnosticStatus']
        self._kv = t['diagnostic_msgs/msg/KeyValue']
        self._path = t['nav_msgs/msg/Path']

    def stamp(self, t_ns):
        """Return a builtin_interfaces/Time of integer nanoseconds ``t_ns``."""
        t_ns = int(t_ns)
        return self._time(sec=t_ns // NS_PER_S, nanosec=t_ns % NS_PER_S)

    def header(self, t_ns, frame_id=''):
        """Return a std_msgs/Header stamped ``t_ns``."""
        return self._header(stamp=self.stamp(t_ns), frame_id=frame_id)

    def serialize(self, msg):
        """Return the CDR bytes of a typestore message."""
        return bytes(self.store.serialize_cdr(msg, msg.__msgtype__))

    def joint_state(self, t_ns, position=(), velocity=(), effort=(), names=JOINT_NAMES):
        """Return a sensor_msgs/JointState; arrays (n,) rad, rad/s, N·m (m, m/s, N)."""
        return self._js(header=self.header(t_ns), name=list(names),
                        position=np.asarray(position, dtype=np.float64),
                        velocity=np.asarray(velocity, dtype=np.float64),
                        effort=np.asarray(effort, dtype=np.float64))

    def reference(self, t_ns, q_d, qd_d, qdd_d, names=JOINT_NAMES):
        """Return a one-point trajectory_msgs/JointTrajectory (q_d, q̇_d, q̈_d)."""
        f64 = np.float64
        point = self._point(positions=np.asarray(q_d, dtype=f64),
                            velocities=np.asarray(qd_d, dtype=f64),
                            accelerations=np.asarray(qdd_d, dtype=f64),
                            effort=np.zeros(0, dtype=f64),
                            time_from_start=self._duration(sec=0, nanosec=0))
        return self._traj(header=self.header(t_ns), joint_names=list(names), points=[point])

    def pose(self, t_ns, p, frame_id='base'):
        """Return a geometry_msgs/PoseStamped at position p (3,) m, identity orientation."""
        pose = self._pose(position=self._point3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                          orientation=self._quat(x=0.0, y=0.0, z=0.0, w=1.0))
        return self._pose_stamped(header=self.header(t_ns, frame_id), pose=pose)

    def path(self, t_ns, points, frame_id='base'):
        """Return a nav_msgs/Path through points (M, 3) m."""
        return self._path(header=self.header(t_ns, frame_id),
                          poses=[self.pose(t_ns, p, frame_id) for p in points])

    def clock(self, t_ns):
        """Return a rosgraph_msgs/Clock of ``t_ns``."""
        return self._clock(clock=self.stamp(t_ns))

    def diagnostics(self, t_ns, name, values, hardware_id='', level=0, message='ok'):
        """Return a diagnostic_msgs/DiagnosticArray with one status of key/value strings."""
        status = self._diag(level=level, name=name, message=message, hardware_id=hardware_id,
                            values=[self._kv(key=k, value=str(v)) for k, v in values.items()])
        return self._diag_array(header=self.header(t_ns), status=[status])


def write_run_bag(path, t_ns, q, qd, effort, q_d, qd_d=None, qdd_d=None, *, p_tip=None,
                  p_ref=None, diagnostics=(), custom_data=None, storage='mcap',
                  roll_period_ns=2 * NS_PER_S, namespace=''):
    """
    Write a synthetic run bag at ``path`` with the graph's topics; return the path.

    ``t_ns`` (N,) int ns; ``q``, ``qd``, ``effort``, ``q_d``, ``qd_d``, ``qdd_d`` (N, 3);
    ``p_tip``, ``p_ref`` (N, 3) m or None; ``diagnostics`` a sequence of
    (t_ns, name, {key: value}); ``namespace`` prefixes the relative topic names.
    """
    f = MessageFactory()
    n = len(t_ns)
    zeros = np.zeros_like(np.asarray(q_d, dtype=float))
    qd_d = zeros if qd_d is None else qd_d
    qdd_d = zeros if qdd_d is None else qdd_d
    ns = '/' + namespace.strip('/') if namespace.strip('/') else ''
    with SegmentedBagWriter(path, storage=storage, roll_period_ns=roll_period_ns,
                            custom_data=custom_data) as writer:
        clock = writer.add_topic('/clock', 'rosgraph_msgs/msg/Clock', [STREAM_QOS])
        js = writer.add_topic(f'{ns}/joint_states', 'sensor_msgs/msg/JointState', [STREAM_QOS])
        cmd = writer.add_topic(f'{ns}/effort_command', 'sensor_msgs/msg/JointState',
                               [STREAM_QOS])
        ref = writer.add_topic(f'{ns}/reference', 'trajectory_msgs/msg/JointTrajectory',
                               [STREAM_QOS])
        diag = writer.add_topic(f'{ns}/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray',
                                [DIAGNOSTICS_QOS])
        if p_tip is not None:
            tip = writer.add_topic(f'{ns}/tip_pose', 'geometry_msgs/msg/PoseStamped',
                                   [STREAM_QOS])
            goal = writer.add_topic(f'{ns}/reference_pose', 'geometry_msgs/msg/PoseStamped',
                                    [STREAM_QOS])
            latched = writer.add_topic(f'{ns}/reference_path', 'nav_msgs/msg/Path',
                                       [LATCHED_QOS])
            writer.write(latched, int(t_ns[0]), f.serialize(f.path(t_ns[0], p_ref[::50])))
        pending = sorted(diagnostics, key=lambda d: d[0])
        for k in range(n):
            t = int(t_ns[k])
            writer.write(clock, t, f.serialize(f.clock(t)), t)
            writer.write(js, t, f.serialize(f.joint_state(t, q[k], qd[k], effort[k])), t)
            writer.write(ref, t, f.serialize(f.reference(t, q_d[k], qd_d[k], qdd_d[k])), t)
            writer.write(cmd, t, f.serialize(f.joint_state(t, effort=effort[k])), t)
            if p_tip is not None:
                writer.write(tip, t, f.serialize(f.pose(t, p_tip[k])), t)
                writer.write(goal, t, f.serialize(f.pose(t, p_ref[k])), t)
            while pending and pending[0][0] <= t:
                td, name, values = pending.pop(0)
                writer.write(diag, int(td), f.serialize(f.diagnostics(td, name, values)), t)
    return path
