"""
Shared node plumbing of the two controllers: parameters, topics, pairing, diagnostics.

A controller node subscribes `joint_states` and `reference`, pairs them by stamp
(pairing.py: lockstep or real time) and publishes one `effort_command` per pair, stamped
with the state's stamp and named in the model's joint order (docs/interfaces.md).  The
law itself is a pure controller object (controllers.py); subclasses only name the node,
its extra parameters and the controller class.
"""

import math
import time

from davinci_dynamics import ros_interfaces as ri
from davinci_dynamics.model import load_model
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from . import pairing
from .controllers import ControllerConfig, parse_config

_DEFAULTS = ControllerConfig()

# name: (default or None for "not set", description, dynamic typing)
COMMON_PARAMETERS = {
    'model': (_DEFAULTS.model, 'model preset (default | seed) or path to a YAML model file',
              False),
    'natural_frequency_hz': (_DEFAULTS.natural_frequency_hz[0],
                             'natural frequency f_n of each joint loop in Hz: one value or a '
                             'list of 3 (w_n = 2 pi f_n)', True),
    'damping_ratio': (_DEFAULTS.damping_ratio[0],
                      'damping ratio zeta of each joint loop: one value or a list of 3', True),
    'control_period_s': (_DEFAULTS.control_period_s,
                         'control period T in s, used for the stability report', False),
    'mode': (_DEFAULTS.mode, "'lockstep' (answer each stamp once state and reference are "
             "held) or 'realtime' (answer each state with the latest reference)", False),
    'min_phase_margin_deg': (_DEFAULTS.min_phase_margin_deg,
                             'warn at start-up when a loop phase margin is below this, deg',
                             False),
    'diagnostics_period_s': (_DEFAULTS.diagnostics_period_s,
                             'publish diagnostics every this much simulation time, s', False),
}
REJECT_LOG_PERIOD_S = 2.0
EXIT_CONFIG_ERROR = 2


class ControllerNodeBase(Node):
    """Base of the controller nodes; subclasses set NODE_NAME, EXTRA_PARAMETERS, CONTROLLER."""

    NODE_NAME = ''
    EXTRA_PARAMETERS = {}
    CONTROLLER = None

    def __init__(self, **kwargs):
        """Read parameters, build the controller, log its report, create the interfaces."""
        super().__init__(self.NODE_NAME, **kwargs)
        try:
            self.cfg = self._read_config()
            self.model = load_model(self.cfg.model)
            self.controller = self.CONTROLLER(self.model, self.cfg)
        except ValueError as exc:   # ModelError is a ValueError; so are parameter errors
            self.get_logger().error(f'cannot start: {exc}')
            self.destroy_node()
            raise SystemExit(EXIT_CONFIG_ERROR) from None
        self.joint_names = tuple(self.model.joint_names)
        self.pairer = pairing.make_pairer(self.cfg.mode)
        self.rejected = {'joint_names': 0, 'malformed': 0, 'not_finite': 0,
                         'effort_not_finite': 0}
        self.answers = 0
        self._last_reject_log = {}
        self._next_diag_ns = None
        self._diag_period_ns = int(round(self.cfg.diagnostics_period_s * 1e9))
        self._last_wall_diag = None

        log = self.get_logger()
        for line in self.controller.summary_lines():
            log.info(line)
        self.warnings = self.controller.margin_warnings()
        for text in self.warnings:
            log.warning(text)

        self.pub_cmd = self.create_publisher(JointState, ri.EFFORT_COMMAND, ri.STREAM_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, ri.DIAGNOSTICS,
                                              ri.DIAGNOSTICS_QOS)
        self.sub_state = self.create_subscription(JointState, ri.JOINT_STATES,
                                                  self._on_state, ri.STREAM_QOS)
        self.sub_ref = self.create_subscription(JointTrajectory, ri.REFERENCE,
                                                self._on_reference, ri.STREAM_QOS)
        log.info(f'{self.NODE_NAME} ready: mode {self.cfg.mode}, joints {self.joint_names}')

    # ----------------------------------------------------------------- parameters
    def _read_config(self):
        """Declare every parameter with a descriptor; read them once into a ControllerConfig."""
        table = dict(COMMON_PARAMETERS, **self.EXTRA_PARAMETERS)
        for name, (default, text, dynamic) in table.items():
            descriptor = ParameterDescriptor(description=text, read_only=True,
                                             dynamic_typing=dynamic or default is None)
            self.declare_parameter(name, default, descriptor)
        values = {}
        for name in table:
            value = self.get_parameter(name).value
            if value is not None:
                values[name] = list(value) if isinstance(value, (list, tuple)) or (
                    hasattr(value, 'tolist') and not np.isscalar(value)) else value
        return parse_config(values)

    # ----------------------------------------------------------------- callbacks
    def _on_state(self, msg):
        t_ns = ri.stamp_to_ns(msg.header.stamp)
        if list(msg.name) != list(self.joint_names):
            self._reject('joint_names', f'joint_states stamped {t_ns} ns names {list(msg.name)}'
                         f', expected {list(self.joint_names)} in this order')
            return
        if len(msg.position) != 3 or len(msg.velocity) != 3:
            self._reject('malformed', f'joint_states stamped {t_ns} ns has '
                         f'{len(msg.position)} positions and {len(msg.velocity)} velocities, '
                         'expected 3 and 3')
            return
        q = np.array(msg.position, dtype=float)
        qd = np.array(msg.velocity, dtype=float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
            self._reject('not_finite', f'joint_states stamped {t_ns} ns is not finite: '
                         f'q = {q.tolist()}, qd = {qd.tolist()}; no command published')
            return
        self._answer(self.pairer.add_state(t_ns, (q, qd)))

    def _on_reference(self, msg):
        try:
            t_ns, q_d, qd_d, qdd_d = ri.reference_from_msg(msg)
        except ValueError as exc:
            self._reject('malformed', f'reference: {exc}')
            return
        if list(msg.joint_names) != list(self.joint_names):
            self._reject('joint_names', f'reference stamped {t_ns} ns names '
                         f'{list(msg.joint_names)}, expected {list(self.joint_names)}')
            return
        # Empty velocities / accelerations mean zero (trajectory_msgs convention).
        qd_d = np.zeros(3) if qd_d.size == 0 else qd_d
        qdd_d = np.zeros(3) if qdd_d.size == 0 else qdd_d
        if q_d.shape != (3,) or qd_d.shape != (3,) or qdd_d.shape != (3,):
            self._reject('malformed', f'reference stamped {t_ns} ns must hold 3 positions '
                         'and 3 (or no) velocities and accelerations')
            return
        if not all(np.all(np.isfinite(v)) for v in (q_d, qd_d, qdd_d)):
            self._reject('not_finite', f'reference stamped {t_ns} ns is not finite')
            return
        self._answer(self.pairer.add_reference(t_ns, (q_d, qd_d, qdd_d)))

    def _answer(self, pair):
        if pair is None:
            return
        q, qd = pair.state
        q_d, qd_d, qdd_d = pair.reference
        tau = self.controller.compute(q, qd, q_d, qd_d, qdd_d)
        if not np.all(np.isfinite(tau)):
            self._reject('effort_not_finite', f'effort for {pair.t_ns} ns is not finite '
                         f'({np.asarray(tau).tolist()}); no command published')
            return
        self.pub_cmd.publish(ri.effort_command_msg(pair.t_ns, self.joint_names, tau))
        self.answers += 1
        if self._next_diag_ns is None or pair.t_ns >= self._next_diag_ns:
            self._next_diag_ns = pair.t_ns + self._diag_period_ns
            self.publish_diagnostics(pair.t_ns)

    # ----------------------------------------------------------------- reporting
    def _reject(self, reason, text):
        self.rejected[reason] += 1
        now = time.monotonic()
        last = self._last_reject_log.get(reason)
        if last is None or now - last >= REJECT_LOG_PERIOD_S:
            self._last_reject_log[reason] = now
            self.get_logger().error(f'rejected ({reason}, {self.rejected[reason]} so far): '
                                    f'{text}')
        if self._last_wall_diag is None or now - self._last_wall_diag >= 1.0:
            self.publish_diagnostics(None)

    def diagnostic_values(self):
        """Return the diagnostics key/value pairs as a list of (key, str)."""
        st = self.pairer.stats
        ctl = self.controller
        values = [('mode', self.cfg.mode), ('answers', str(self.answers)),
                  ('rejected', str(sum(self.rejected.values())))]
        values += [(f'rejected_{k}', str(v)) for k, v in self.rejected.items()]
        values += [('repeated', str(st.repeated)), ('stale_states', str(st.stale_states)),
                   ('stale_references', str(st.stale_references)),
                   ('dropped_states', str(st.dropped_states)),
                   ('dropped_references', str(st.dropped_references)),
                   ('unmatched_states', str(st.unmatched_states)),
                   ('kp', _fmt(ctl.kp)), ('kd', _fmt(ctl.kd)),
                   ('control_period_s', repr(self.cfg.control_period_s)),
                   ('delay_steps', str(self.cfg.delay_steps))]
        for label, margins in ctl.margins.items():
            key = label.replace(' ', '_').replace('-', '_')
            values.append((f'phase_margin_deg_{key}',
                           _fmt([m.phase_margin_deg for m in margins])))
            values.append((f'stable_{key}', ' '.join(str(m.stable) for m in margins)))
        return values

    def publish_diagnostics(self, t_ns):
        """Publish one DiagnosticArray stamped t_ns (sim time; None: the node clock)."""
        self._last_wall_diag = time.monotonic()
        msg = DiagnosticArray()
        if t_ns is None:
            msg.header.stamp = self.get_clock().now().to_msg()
        else:
            msg.header.stamp = ri.ns_to_stamp(t_ns)
        status = DiagnosticStatus()
        status.name = f'{self.get_name()}: {self.controller.kind} controller'
        status.hardware_id = self.model.name
        bad = sum(self.rejected.values())
        unstable = [f'{label} {name}' for label, ms in self.controller.margins.items()
                    for name, m in zip(self.joint_names, ms) if not m.stable]
        if unstable:
            status.level = DiagnosticStatus.WARN
            status.message = 'linear analysis: unstable loop ' + ', '.join(unstable)
        elif bad:
            status.level, status.message = DiagnosticStatus.WARN, f'{bad} inputs rejected'
        elif self.warnings:
            status.level, status.message = DiagnosticStatus.WARN, 'low phase margin'
        else:
            status.level, status.message = DiagnosticStatus.OK, 'running'
        status.values = [KeyValue(key=k, value=v) for k, v in self.diagnostic_values()]
        msg.status = [status]
        self.pub_diag.publish(msg)


def _fmt(values):
    return ' '.join('nan' if math.isnan(float(v)) else f'{float(v):.6g}' for v in values)
