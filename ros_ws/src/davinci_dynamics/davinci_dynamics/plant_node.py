"""
plant_node: integrate the arm and publish its state, in lockstep or in real time.

Thin wrapper over davinci_dynamics.plant.Plant; the protocol is docs/interfaces.md.
Lockstep: publish state t_k, wait for the effort command stamped t_k, integrate, repeat;
no answer within lockstep_timeout_s -> brakes, ERROR diagnostic, exit code 3.
Real time: a wall timer steps the plant with the latest valid command; no valid command
for command_timeout_s -> brakes until commands come back; overruns are counted.
"""

from dataclasses import dataclass
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from . import ros_interfaces as ri
from .command_check import check_command, CommandError, REASONS
from .kinematics import tip_pose
from .model import load_model
from .plant import Plant, PlantConfig
from .ros_node_runner import main_for

EXIT_LOCKSTEP_TIMEOUT = 3
EXIT_STARTUP_TIMEOUT = 4
EXIT_DIVERGED = 5

PARAMETERS = {
    # name: (default, description)
    'model': ('default', 'model preset (default | seed) or path to a YAML model file'),
    'mode': ('lockstep', 'lockstep | realtime (design §7)'),
    'control_period_s': (0.001, 'control period T in s (a whole number of ns)'),
    'substeps': (2, 'RK4 sub-steps per control period'),
    'duration_s': (10.0, 'simulated time after which the plant stops and exits 0, s'),
    'q0': ([0.0, 0.0, 0.12], 'initial q: rad, rad, m'),
    'qd0': ([0.0, 0.0, 0.0], 'initial qd: rad/s, rad/s, m/s'),
    'friction_viscous': ([0.0, 0.0, 0.0], 'viscous friction per joint: N m s/rad, N s/m'),
    'torque_noise_power': ([0.0, 0.0, 0.0], 'band-limited white noise power (N m)^2 s'),
    'torque_noise_seed': (1, 'seed of the torque noise'),
    'measurement_noise_std': ([0.0, 0.0, 0.0], 'std of the noise on measured q: rad, m'),
    'measurement_noise_std_qd': ([0.0, 0.0, 0.0], 'std of the noise on measured qd'),
    'measurement_seed': (2, 'seed of the measurement noise'),
    'hard_stops': (True, 'treat joint position limits as inelastic hard stops'),
    'saturate': (True, 'saturate efforts at the model effort limits'),
    'effort_sanity_bound': (1e9, 'reject commands above this magnitude (N m, N): a bug, '
                                 'not a control action; saturation handles the rest'),
    'lockstep_timeout_s': (2.0, 'lockstep: wall time to wait for an answer, s'),
    'startup_timeout_s': (60.0, 'wall time to wait for peers and the first answer, s'),
    'startup_retry_s': (0.5, 'republish the t = 0 state this often until the first answer'),
    'settle_s': (0.3, 'wall time to wait after the peers are matched, before t = 0'),
    'min_command_publishers': (1, 'peers: publishers on effort_command to wait for'),
    'min_state_subscribers': (1, 'peers: subscribers on joint_states to wait for'),
    'min_clock_subscribers': (1, 'peers: subscribers on /clock to wait for'),
    'command_timeout_s': (0.05, 'realtime: brake when the last valid command is older, s'),
    'diagnostics_period_steps': (100, 'publish diagnostics every this many steps'),
}


@dataclass(frozen=True)
class PlantNodeConfig:
    """Everything the plant node reads from its parameters, read once."""

    model: str
    mode: str
    plant: PlantConfig
    duration_s: float
    effort_sanity_bound: float
    lockstep_timeout_s: float
    startup_timeout_s: float
    startup_retry_s: float
    settle_s: float
    min_command_publishers: int
    min_state_subscribers: int
    min_clock_subscribers: int
    command_timeout_s: float
    diagnostics_period_steps: int


def read_config(node):
    """Declare every parameter with a descriptor and read them into a PlantNodeConfig."""
    for name, (default, text) in PARAMETERS.items():
        node.declare_parameter(name, default, ParameterDescriptor(description=text))
    p = {name: node.get_parameter(name).value for name in PARAMETERS}
    if p['mode'] not in ('lockstep', 'realtime'):
        raise ValueError(f"parameter mode must be 'lockstep' or 'realtime', got {p['mode']!r}")
    plant = PlantConfig(
        control_period_s=float(p['control_period_s']), substeps=int(p['substeps']),
        q0=tuple(p['q0']), qd0=tuple(p['qd0']), friction_viscous=tuple(p['friction_viscous']),
        torque_noise_power=tuple(p['torque_noise_power']),
        torque_noise_seed=int(p['torque_noise_seed']),
        measurement_noise_std=tuple(p['measurement_noise_std']),
        measurement_noise_std_qd=tuple(p['measurement_noise_std_qd']),
        measurement_seed=int(p['measurement_seed']), hard_stops=bool(p['hard_stops']),
        saturate=bool(p['saturate']))
    rest = {k: p[k] for k in PARAMETERS if k in PlantNodeConfig.__dataclass_fields__}
    return PlantNodeConfig(plant=plant, **rest)


class PlantNode(Node):
    """Publish joint_states, tip_pose, /clock and diagnostics; consume effort_command."""

    def __init__(self, **kwargs):
        """Read parameters, build the plant, create the interfaces; t = 0 waits for peers."""
        super().__init__('plant_node', **kwargs)
        self.cfg = read_config(self)
        self.model = load_model(self.cfg.model)
        self.plant = Plant(self.model, self.cfg.plant)
        self.period_ns = self.cfg.plant.period_ns
        self.end_k = int(round(self.cfg.duration_s * 1e9 / self.period_ns))
        self.sanity_bound = np.full(3, float(self.cfg.effort_sanity_bound))
        self.lockstep = self.cfg.mode == 'lockstep'
        self.done = False
        self.exit_code = 0
        self.started = False
        self.rejected = dict.fromkeys(REASONS, 0)
        self.answers = 0
        self.duplicates = 0
        self._answered = None
        self.overruns = 0
        self.brake_events = 0
        self.status = (DiagnosticStatus.OK, 'waiting for peers')
        self._created = time.monotonic()
        self._matched_at = None
        self._published_at = None
        self._first_answer = False
        self._last_reject_log = {}
        self._latest_cmd = None          # realtime: (wall time, tau)
        self._last_tick = None

        self.pub_clock = self.create_publisher(Clock, ri.CLOCK, ri.CLOCK_QOS)
        self.pub_state = self.create_publisher(JointState, ri.JOINT_STATES, ri.STREAM_QOS)
        self.pub_tip = self.create_publisher(PoseStamped, ri.TIP_POSE, ri.STREAM_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, ri.DIAGNOSTICS,
                                              ri.DIAGNOSTICS_QOS)
        self.sub_cmd = self.create_subscription(JointState, ri.EFFORT_COMMAND,
                                                self._on_command, ri.STREAM_QOS)
        self.watchdog = self.create_timer(0.02, self._watchdog)
        self.tick_timer = None
        self.get_logger().info(
            f'{self.cfg.mode} plant: model {self.model.name!r}, T = '
            f'{self.cfg.plant.control_period_s} s x {self.cfg.plant.substeps} RK4 sub-steps, '
            f'duration {self.cfg.duration_s} s, q0 = {list(self.cfg.plant.q0)}')

    # -- start-up ---------------------------------------------------------------------
    def _peers_matched(self):
        return (self.sub_cmd.get_publisher_count() >= self.cfg.min_command_publishers
                and self.pub_state.get_subscription_count() >= self.cfg.min_state_subscribers
                and self.pub_clock.get_subscription_count() >= self.cfg.min_clock_subscribers)

    def _start(self):
        self.started = True
        self.status = (DiagnosticStatus.OK, 'running')
        self.get_logger().info('peers matched: t = 0')
        if self.lockstep:
            self._publish_state()
        else:
            self._publish_state()
            self._last_tick = time.monotonic()
            self.tick_timer = self.create_timer(self.cfg.plant.control_period_s, self._tick)

    def _watchdog(self):
        if self.done:
            return
        now = time.monotonic()
        if not self.started:
            if self._matched_at is None and self._peers_matched():
                self._matched_at = now
            if self._matched_at is not None and now - self._matched_at >= self.cfg.settle_s:
                self._start()
            elif now - self._created > self.cfg.startup_timeout_s:
                self._fail(EXIT_STARTUP_TIMEOUT, 'peers not matched within startup_timeout_s '
                           f'= {self.cfg.startup_timeout_s} s (effort_command publishers '
                           f'{self.sub_cmd.get_publisher_count()}, joint_states subscribers '
                           f'{self.pub_state.get_subscription_count()}, /clock subscribers '
                           f'{self.pub_clock.get_subscription_count()})', brake=False)
            return
        if not self.lockstep:
            return
        waited = now - self._published_at
        if not self._first_answer:
            if now - self._created > self.cfg.startup_timeout_s:
                self._fail(EXIT_STARTUP_TIMEOUT, 'no answer to the t = 0 state within '
                           f'startup_timeout_s = {self.cfg.startup_timeout_s} s')
            elif waited >= self.cfg.startup_retry_s:
                self._publish_state()     # a late joiner missed it: same state, same stamp
        elif waited > self.cfg.lockstep_timeout_s:
            self._fail(EXIT_LOCKSTEP_TIMEOUT,
                       f'no valid effort_command for t = {self.plant.t_ns * 1e-9:.6f} s within '
                       f'lockstep_timeout_s = {self.cfg.lockstep_timeout_s} s: brakes engaged')

    # -- lockstep -------------------------------------------------------------------
    def _on_command(self, msg):
        if not self.started or self.done:
            return
        expected = self.plant.t_ns
        stamp = ri.stamp_to_ns(msg.header.stamp)
        if self.lockstep and stamp == expected - self.period_ns and stamp == self._answered:
            # the controller answered a republished start-up state twice: benign, not a fault
            self.duplicates += 1
            return
        try:
            tau = check_command(msg.name, msg.effort, stamp,
                                expected, self.model.joint_names, self.sanity_bound,
                                lockstep=self.lockstep,
                                max_age_ns=int(self.cfg.command_timeout_s * 1e9))
        except CommandError as err:
            self._reject(err)
            return
        self.answers += 1
        if not self.lockstep:
            self._latest_cmd = (time.monotonic(), tau)
            if self.plant.braked:
                self.plant.release_brake()
                self.get_logger().info('valid commands again: brakes released')
            return
        self._first_answer = True
        self._answered = stamp
        self._advance(tau)

    def _advance(self, tau):
        try:
            self.plant.step(tau)
        except FloatingPointError as err:
            self._fail(EXIT_DIVERGED, str(err))
            return
        self._publish_state()
        if self.plant.k >= self.end_k:
            self._finish()

    # -- real time ------------------------------------------------------------------
    def _tick(self):
        if self.done:
            return
        now = time.monotonic()
        if now - self._last_tick > 1.5 * self.cfg.plant.control_period_s:
            self.overruns += 1
        self._last_tick = now
        cmd = self._latest_cmd
        if cmd is None or now - cmd[0] > self.cfg.command_timeout_s:
            if not self.plant.braked:
                self.brake_events += 1
                self.plant.engage_brake()
                self.status = (DiagnosticStatus.WARN, 'command timeout: brakes engaged')
                self.get_logger().warn(
                    f'no valid command for {self.cfg.command_timeout_s} s at t = '
                    f'{self.plant.t_ns * 1e-9:.3f} s: brakes engaged')
            tau = np.zeros(3)
        else:
            tau = cmd[1]
            self.status = (DiagnosticStatus.OK, 'running')
        self._advance(tau)

    # -- output ---------------------------------------------------------------------
    def _publish_state(self):
        t_ns = self.plant.t_ns
        q, qd = self.plant.measure()
        clock = Clock()
        clock.clock = ri.ns_to_stamp(t_ns)
        self.pub_clock.publish(clock)
        self.pub_state.publish(ri.joint_state_msg(t_ns, self.model.joint_names, q, qd,
                                                  self.plant.tau_applied))
        pose = PoseStamped()
        pose.header.stamp = clock.clock
        pose.header.frame_id = 'base'
        ri.fill_pose(pose.pose, *tip_pose(self.model, self.plant.q))
        self.pub_tip.publish(pose)
        self._published_at = time.monotonic()
        if self.plant.k % self.cfg.diagnostics_period_steps == 0:
            self.publish_diagnostics()

    def publish_diagnostics(self):
        """Publish the plant's counters and status on diagnostics."""
        level, message = self.status
        values = {'mode': self.cfg.mode, 't_s': f'{self.plant.t_ns * 1e-9:.9f}',
                  'steps': str(self.plant.k), 'answers': str(self.answers),
                  'duplicate_answers': str(self.duplicates),
                  'braked': str(self.plant.braked), 'overruns': str(self.overruns),
                  'brake_events': str(self.brake_events),
                  'saturation_count': ','.join(str(int(c)) for c in self.plant.saturation_count),
                  'hard_stop_count': ','.join(str(int(c)) for c in self.plant.stop_count),
                  'rejected_total': str(sum(self.rejected.values()))}
        values.update({f'rejected_{k}': str(v) for k, v in self.rejected.items()})
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: plant',
                                  message=message, hardware_id=self.model.name)
        status.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        array = DiagnosticArray()
        array.header.stamp = ri.ns_to_stamp(self.plant.t_ns)
        array.status = [status]
        self.pub_diag.publish(array)

    def _reject(self, err):
        self.rejected[err.reason] += 1
        now = time.monotonic()
        if now - self._last_reject_log.get(err.reason, -1e9) >= 1.0:   # throttle per reason
            self._last_reject_log[err.reason] = now
            self.get_logger().error(f'rejected effort_command ({err.reason}): {err} '
                                    f'[{self.rejected[err.reason]} so far]')

    def _finish(self):
        self.status = (DiagnosticStatus.OK, 'finished')
        self.publish_diagnostics()
        self.get_logger().info(
            f'finished at t = {self.plant.t_ns * 1e-9:.6f} s after {self.plant.k} steps; '
            f'rejected {sum(self.rejected.values())}, saturated '
            f'{self.plant.saturation_count.tolist()}, overruns {self.overruns}')
        self.done = True

    def _fail(self, code, message, brake=True):
        if brake:
            self.plant.engage_brake()
            self.brake_events += 1
        self.status = (DiagnosticStatus.ERROR, message)
        self.get_logger().error(message)
        if brake and self.started:
            self._publish_state()
        self.publish_diagnostics()
        self.exit_code = code
        self.done = True


main = main_for(PlantNode)
