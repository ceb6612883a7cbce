"""
ROS 2 node publishing the joint reference for every /clock tick (lockstep protocol).

On start: read the parameters once, load the model, build the reference and run the
pre-flight check (exit code 2 with the message when it fails), then publish
`reference_path` once (latched) and a diagnostic.  For each /clock tick t_k it publishes
`reference` (one-point JointTrajectory) and `reference_pose` (PoseStamped, frame `base`)
stamped t_k with the sample at t = t_k * 1e-9; the same tick republished gives the same
messages.  SIGINT or SIGTERM ends it cleanly with exit code 0.
"""

from dataclasses import dataclass
import signal
import sys

from davinci_dynamics import ros_interfaces as rif
from davinci_dynamics.model import load_model
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path as PathMsg
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
import rclpy
from rclpy.exceptions import ParameterException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from trajectory_msgs.msg import JointTrajectory

from .preflight import preflight
from .reference import build_reference, ReferenceConfig

FRAME_ID = 'base'
EXIT_REFUSED = 2

_D, _S, _I, _DA = (ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING,
                   ParameterType.PARAMETER_INTEGER, ParameterType.PARAMETER_DOUBLE_ARRAY)
# name: (default, type, description)
PARAMETERS = {
    'model': ('default', _S, "model preset ('default' | 'seed') or path to a YAML model file"),
    'kind': ('suture', _S, "reference kind: 'suture' (seed §5) or 'step' (seed §3.1, §4.1)"),
    'path_preset': ('default', _S, "suture path preset: 'default' (surgical) or 'seed'"),
    'path_file': ('', _S, 'YAML path file (L, rho, R_alpha, p_alpha); overrides path_preset'),
    'time_law': ('cubic', _S, "'cubic' (seed eq. 59) or 'rest_at_corners'"),
    't_f_s': (10.0, _D, 'duration of the path, s'),
    'step_target': ([0.5, 0.5, 0.12], _DA, 'q_d of a step reference (rad, rad, m)'),
    'min_insertion_m': (0.02, _D, 'pre-flight: least insertion (distance to the RCM), m'),
    'min_cos_pitch': (0.1, _D, 'pre-flight: least |cos pitch| (yaw-axis singularity)'),
    'path_samples': (400, _I, 'poses in the published reference_path'),
    'preflight_samples': (4001, _I, 'samples of the pre-flight check, in s and in t'),
}


@dataclass(frozen=True)
class NodeSettings:
    """The node's parameters, read once at start-up."""

    model: str
    reference: ReferenceConfig
    path_samples: int


def _float(name, value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f'parameter {name}: must be a number, got {value!r}')
    return float(value)


def reference_config_from_parameters(values):
    """Return (ReferenceConfig, path_samples) from a dict of parameter values."""
    path_samples = int(values['path_samples'])
    if path_samples < 2:
        raise ValueError(f'parameter path_samples: must be >= 2, got {path_samples}')
    target = values['step_target']
    if isinstance(target, (str, bytes)) or not hasattr(target, '__len__'):
        raise ValueError(f'parameter step_target: must be a list of 3 numbers, got {target!r}')
    config = ReferenceConfig.from_dict({
        'kind': values['kind'], 'path_preset': values['path_preset'],
        'path_file': values['path_file'], 'time_law': values['time_law'],
        't_f': _float('t_f_s', values['t_f_s']),
        'step_target': [_float('step_target', x) for x in target],
        'min_insertion_m': _float('min_insertion_m', values['min_insertion_m']),
        'min_cos_pitch': _float('min_cos_pitch', values['min_cos_pitch']),
        'preflight_samples': int(values['preflight_samples'])})
    return config, path_samples


def pose_stamped(t_ns, p, R):
    """Return a PoseStamped in frame `base` stamped t_ns for p (3,) m and R (3, 3)."""
    msg = PoseStamped()
    msg.header.stamp = rif.ns_to_stamp(t_ns)
    msg.header.frame_id = FRAME_ID
    rif.fill_pose(msg.pose, p, R)
    return msg


def path_message(reference, n):
    """Return the nav_msgs/Path of reference (about n poses, stamped at the time of each)."""
    msg = PathMsg()
    msg.header.frame_id = FRAME_ID
    msg.header.stamp = rif.ns_to_stamp(0)
    if reference.kind == 'step':
        msg.poses = [pose_stamped(0, *reference.pose(0.0))]
        return msg
    s_values, p, R = reference.placed.sample_poses(n)
    msg.poses = [pose_stamped(int(round(reference.time_of(s) * 1e9)), p[k], R[k])
                 for k, s in enumerate(s_values)]
    return msg


class TrajectoryNode(Node):
    """Publish the reference for every /clock tick; refuse to start if the pre-flight fails."""

    def __init__(self, **kwargs):
        """
        Read parameters, build and check the reference, then create the interfaces.

        Raises ValueError (PreflightError, ConfigError, ModelError) after destroying the
        node when the configuration is refused; nothing has been published then.
        """
        super().__init__('trajectory_node', **kwargs)
        try:
            self.settings = self._read_parameters()
            self.model = load_model(self.settings.model)
            config = self.settings.reference
            self.reference = build_reference(self.model, config)
            self.report = preflight(self.reference, config.min_insertion_m,
                                    config.min_cos_pitch, config.preflight_samples,
                                    config.check_velocity)
        except (ValueError, ParameterException):
            self.destroy_node()
            raise
        self.get_logger().info(f'{self.reference.describe()}; model {self.model.name!r}')
        self.get_logger().info(self.report.describe())
        self.names = tuple(self.model.joint_names)
        self.ticks = 0
        self._pub_ref = self.create_publisher(JointTrajectory, rif.REFERENCE, rif.STREAM_QOS)
        self._pub_pose = self.create_publisher(PoseStamped, rif.REFERENCE_POSE, rif.STREAM_QOS)
        self._pub_path = self.create_publisher(PathMsg, rif.REFERENCE_PATH, rif.LATCHED_QOS)
        self._pub_diag = self.create_publisher(
            DiagnosticArray, rif.DIAGNOSTICS, rif.DIAGNOSTICS_QOS)
        self._pub_path.publish(path_message(self.reference, self.settings.path_samples))
        self._sub_clock = self.create_subscription(Clock, rif.CLOCK, self._on_clock,
                                                   rif.CLOCK_QOS)

    def _read_parameters(self):
        for name, (default, ptype, text) in PARAMETERS.items():
            # Numbers accept integers too (t_f_s:=10): typed here, validated in the config.
            numeric = ptype in (_D, _DA)
            descriptor = ParameterDescriptor(
                name=name, description=text, read_only=True, dynamic_typing=numeric,
                type=ParameterType.PARAMETER_NOT_SET if numeric else ptype)
            self.declare_parameter(name, default, descriptor)
        values = {name: self.get_parameter(name).value for name in PARAMETERS}
        config, path_samples = reference_config_from_parameters(values)
        return NodeSettings(model=str(values['model']), reference=config,
                            path_samples=path_samples)

    def _publish_diagnostic(self, level, message):
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: reference',
                                  message=message[:1000], hardware_id='trajectory')
        status.values = [KeyValue(key='reference', value=self.reference.describe()),
                         KeyValue(key='model', value=self.model.name)]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = rif.ns_to_stamp(0)
        self._pub_diag.publish(msg)

    def messages_at(self, t_ns):
        """Return (reference JointTrajectory, reference_pose PoseStamped) for tick t_ns."""
        t = rif.ns_to_seconds(t_ns)
        q, qd, qdd = self.reference.sample(t)
        p, R = self.reference.pose(t)
        return (rif.reference_msg(t_ns, self.names, q, qd, qdd), pose_stamped(t_ns, p, R))

    def _on_clock(self, msg):
        t_ns = rif.stamp_to_ns(msg.clock)
        try:
            ref, pose = self.messages_at(t_ns)
        except (ValueError, np.linalg.LinAlgError) as exc:
            self.get_logger().error(f'no reference at t = {t_ns} ns: {exc}')
            self._publish_diagnostic(DiagnosticStatus.ERROR, f't = {t_ns} ns: {exc}')
            return
        if self.ticks == 0:
            # Published with the first tick, not at start-up: the plant starts t = 0 only
            # once its peers (the recorder among them) are matched, so it is never missed.
            self._publish_diagnostic(DiagnosticStatus.OK, self.report.describe())
        self._pub_ref.publish(ref)
        self._pub_pose.publish(pose)
        self.ticks += 1


def main(args=None):
    """Run the node until SIGINT/SIGTERM (exit 0); exit 2 if the reference is refused."""
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = []

    def request_stop(signum, _frame):
        stop.append(signum)

    previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
    node = None
    code = 0
    try:
        try:
            node = TrajectoryNode()
        except (ValueError, ParameterException) as exc:
            rclpy.logging.get_logger('trajectory_node').error(
                f'refusing to start: {exc}')
            code = EXIT_REFUSED
        if node is not None:
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            while not stop and rclpy.ok():
                executor.spin_once(timeout_sec=0.1)
            executor.remove_node(node)
            executor.shutdown()
            node.get_logger().info(f'stopping after {node.ticks} ticks')
            node.destroy_node()
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        if rclpy.ok():
            rclpy.shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
