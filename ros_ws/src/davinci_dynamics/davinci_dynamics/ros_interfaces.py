"""
Topic names, QoS profiles and message conversions shared by every node of the graph.

This is the one place that knows how arrays map onto messages, so that the plant,
the controllers, the trajectory node and the recorder agree bit for bit.  It imports
message types and rclpy's QoS classes but no node machinery; the math modules never
import it.

Time convention: every stamp is simulation time t_k = k * period_ns in integer
nanoseconds; pure code receives t = stamp_ns * 1e-9 (a float computed the same way
everywhere, so that the offline closed loop reproduces the ROS graph exactly).
"""

from builtin_interfaces.msg import Duration, Time
import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

# Relative names: one namespace per arm, remappable with --ros-args -r.
JOINT_STATES = 'joint_states'
EFFORT_COMMAND = 'effort_command'
REFERENCE = 'reference'
REFERENCE_POSE = 'reference_pose'
REFERENCE_PATH = 'reference_path'
TIP_POSE = 'tip_pose'
DIAGNOSTICS = 'diagnostics'
CLOCK = '/clock'

# Lockstep needs every sample: reliable, and deep enough that a burst never drops one.
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=100,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
# /clock is reliable here (rclpy's TimeSource subscribes best effort, which matches).
CLOCK_QOS = STREAM_QOS
# The whole path is published once and latched for late joiners (viewers, recorder).
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


def ns_to_stamp(t_ns):
    """Return a builtin_interfaces/Time for an integer time in nanoseconds."""
    t_ns = int(t_ns)
    return Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)


def stamp_to_ns(stamp):
    """Return the integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ns_to_seconds(t_ns):
    """Return simulation time in seconds as every pure module expects it."""
    return int(t_ns) * 1e-9


def joint_state_msg(t_ns, names, position=None, velocity=None, effort=None):
    """Build a sensor_msgs/JointState; arrays of shape (n,) in rad, rad/s, m, m/s, N·m, N."""
    msg = JointState()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.name = list(names)
    if position is not None:
        msg.position = [float(x) for x in position]
    if velocity is not None:
        msg.velocity = [float(x) for x in velocity]
    if effort is not None:
        msg.effort = [float(x) for x in effort]
    return msg


def effort_command_msg(t_ns, names, tau):
    """Build the effort command answering the state stamped t_ns (names + effort only)."""
    return joint_state_msg(t_ns, names, effort=tau)


def reference_msg(t_ns, names, q_d, qd_d, qdd_d):
    """Build a one-point trajectory_msgs/JointTrajectory holding q_d, q̇_d, q̈_d for t_ns."""
    msg = JointTrajectory()
    msg.header.stamp = ns_to_stamp(t_ns)
    msg.joint_names = list(names)
    point = JointTrajectoryPoint()
    point.positions = [float(x) for x in q_d]
    point.velocities = [float(x) for x in qd_d]
    point.accelerations = [float(x) for x in qdd_d]
    point.time_from_start = Duration(sec=0, nanosec=0)
    msg.points = [point]
    return msg


def reference_from_msg(msg):
    """Return (t_ns, q_d, qd_d, qdd_d) from a one-point JointTrajectory reference."""
    if len(msg.points) != 1:
        raise ValueError(f'reference must hold exactly one point, got {len(msg.points)}')
    p = msg.points[0]
    return (stamp_to_ns(msg.header.stamp), np.array(p.positions, dtype=float),
            np.array(p.velocities, dtype=float), np.array(p.accelerations, dtype=float))


def pose_fields(p, R):
    """Return (position xyz, quaternion xyzw) of a position (3,) and rotation matrix (3, 3)."""
    return np.asarray(p, dtype=float), rotation_to_quaternion(R)


def rotation_to_quaternion(R):
    """Return the unit quaternion (x, y, z, w) of a rotation matrix (3, 3), w >= 0."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0.0:
        s = 2.0 * np.sqrt(tr + 1.0)
        w, x = 0.25 * s, (R[2, 1] - R[1, 2]) / s
        y, z = (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        w, x = (R[2, 1] - R[1, 2]) / s, 0.25 * s
        y, z = (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        w, x = (R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s
        y, z = 0.25 * s, (R[1, 2] + R[2, 1]) / s
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        w, x = (R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s
        y, z = (R[1, 2] + R[2, 1]) / s, 0.25 * s
    quat = np.array([x, y, z, w])
    quat /= np.linalg.norm(quat)
    return -quat if quat[3] < 0 else quat


def fill_pose(pose_msg, p, R):
    """Write position (3,) and rotation (3, 3) into a geometry_msgs/Pose in place."""
    pos, quat = pose_fields(p, R)
    pose_msg.position.x, pose_msg.position.y, pose_msg.position.z = (float(v) for v in pos)
    (pose_msg.orientation.x, pose_msg.orientation.y,
     pose_msg.orientation.z, pose_msg.orientation.w) = (float(v) for v in quat)
