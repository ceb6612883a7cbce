"""The PD and computed-torque nodes in-process: lockstep answers, validation, shutdown."""

import math
import os
import signal
import subprocess
import time

from davinci_control import laws
from davinci_control.computed_torque_node import ComputedTorqueNode
from davinci_control.pd_controller_node import PdControllerNode
from davinci_dynamics import dynamics
from davinci_dynamics import ros_interfaces as ri
from davinci_dynamics.model import load_model
from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

DOMAIN_ID = 83
SUBPROCESS_DOMAIN_ID = 84
NAMES = ('yaw', 'pitch', 'insertion')
Q = np.array([0.1, -0.2, 0.12])
QD = np.array([0.3, 0.1, -0.02])
Q_D = np.array([0.12, -0.15, 0.1])
QD_D = np.array([0.05, -0.1, 0.01])
QDD_D = np.array([1.0, -2.0, 0.5])


class Harness:
    """A context, an EventsExecutor, the node under test and a peer node."""

    def __init__(self, node_class, overrides):
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=DOMAIN_ID)
        self.executor = EventsExecutor(context=self.context)
        self.node = node_class(context=self.context, parameter_overrides=[
            Parameter(k, value=v) for k, v in overrides.items()])
        self.peer = rclpy.create_node('control_test_peer', context=self.context)
        self.pub_state = self.peer.create_publisher(JointState, ri.JOINT_STATES, ri.STREAM_QOS)
        self.pub_ref = self.peer.create_publisher(JointTrajectory, ri.REFERENCE, ri.STREAM_QOS)
        self.commands = []
        self.diagnostics = []
        self.peer.create_subscription(JointState, ri.EFFORT_COMMAND, self.commands.append,
                                      ri.STREAM_QOS)
        self.peer.create_subscription(DiagnosticArray, ri.DIAGNOSTICS, self.diagnostics.append,
                                      ri.DIAGNOSTICS_QOS)
        self.executor.add_node(self.node)
        self.executor.add_node(self.peer)
        assert self.spin_until(lambda: (self.pub_state.get_subscription_count() >= 1
                                        and self.pub_ref.get_subscription_count() >= 1
                                        and self.node.pub_cmd.get_subscription_count() >= 1
                                        and self.node.pub_diag.get_subscription_count() >= 1),
                               10.0), 'discovery did not complete'

    def spin_until(self, condition, timeout_s):
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if condition():
                return True
            self.executor.spin_once(timeout_sec=0.01)
        return condition()

    def spin_for(self, duration_s):
        self.spin_until(lambda: False, duration_s)

    def send_state(self, t_ns, q=Q, qd=QD, names=NAMES):
        self.pub_state.publish(ri.joint_state_msg(t_ns, names, q, qd, np.zeros(3)))

    def send_reference(self, t_ns, names=NAMES):
        self.pub_ref.publish(ri.reference_msg(t_ns, names, Q_D, QD_D, QDD_D))

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()
        self.peer.destroy_node()
        self.context.shutdown()


@pytest.fixture
def localhost(monkeypatch):
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')


@pytest.fixture
def pd_harness(localhost):
    h = Harness(PdControllerNode, {'b_max': [0.9, 0.8, 3.0],
                                   'natural_frequency_hz': [40.0, 50.0, 50.0]})
    yield h
    h.close()


@pytest.fixture
def ct_harness(localhost):
    h = Harness(ComputedTorqueNode, {'mass_scale': 0.9, 'natural_frequency_hz': 50.0,
                                     'damping_ratio': 1.0})
    yield h
    h.close()


def pd_expected():
    kp, kd = laws.pd_gains(np.array([0.9, 0.8, 3.0]), np.array([40.0, 50.0, 50.0]), 1.0)
    return laws.pd(Q, QD, Q_D, kp, kd)


def ct_expected():
    kp, kd = laws.computed_torque_gains(np.full(3, 50.0), np.full(3, 1.0))
    return laws.computed_torque(load_model('default').scaled(0.9), Q, QD, Q_D, QD_D, QDD_D,
                                kp, kd)


def check_one_answer(h, t_ns, expected):
    assert h.spin_until(lambda: len(h.commands) >= 1, 5.0), 'no effort_command'
    h.spin_for(0.3)
    assert len(h.commands) == 1
    msg = h.commands[0]
    assert ri.stamp_to_ns(msg.header.stamp) == t_ns
    assert tuple(msg.name) == NAMES
    assert list(msg.position) == [] and list(msg.velocity) == []
    effort = np.array(msg.effort)
    assert effort.tobytes() == np.asarray(expected, dtype=float).tobytes()   # bit-equal


@pytest.mark.parametrize('which', ['pd', 'ct'])
def test_one_answer_per_stamp_bit_equal(which, request):
    h = request.getfixturevalue(f'{which}_harness')
    expected = pd_expected() if which == 'pd' else ct_expected()
    t_ns = 7_000_000
    h.send_state(t_ns)
    h.spin_for(0.2)
    assert h.commands == []          # the state alone does not answer
    h.send_reference(t_ns)
    check_one_answer(h, t_ns, expected)
    assert h.node.answers == 1
    # diagnostics were published with the answer count, gains and margins
    assert h.spin_until(lambda: any(_diag(d).get('answers') == '1' for d in h.diagnostics),
                        3.0)
    values = next(_diag(d) for d in h.diagnostics if _diag(d).get('answers') == '1')
    assert 'kp' in values and 'phase_margin_deg_design' in values


def _diag(msg):
    return {kv.key: kv.value for kv in msg.status[0].values}


def test_different_stamps_wait_for_the_match(pd_harness):
    h = pd_harness
    h.send_state(1_000_000)
    h.send_reference(2_000_000)
    h.spin_for(0.5)
    assert h.commands == []
    h.send_reference(1_000_000)
    check_one_answer(h, 1_000_000, pd_expected())
    h.send_state(2_000_000)
    assert h.spin_until(lambda: len(h.commands) == 2, 5.0)
    assert ri.stamp_to_ns(h.commands[1].header.stamp) == 2_000_000


def test_wrong_joint_names_and_nan_rejected(ct_harness):
    h = ct_harness
    h.send_state(1_000_000, names=('pitch', 'yaw', 'insertion'))
    h.send_reference(1_000_000)
    assert h.spin_until(lambda: h.node.rejected['joint_names'] == 1, 5.0)
    h.send_state(2_000_000, q=np.array([0.0, math.nan, 0.1]))
    h.send_reference(2_000_000)
    assert h.spin_until(lambda: h.node.rejected['not_finite'] == 1, 5.0)
    h.send_reference(3_000_000, names=('a', 'b', 'c'))
    assert h.spin_until(lambda: h.node.rejected['joint_names'] == 2, 5.0)
    h.spin_for(0.3)
    assert h.commands == []
    # a valid pair still gets its answer afterwards
    h.send_state(3_000_000)
    h.send_reference(3_000_000)
    check_one_answer(h, 3_000_000, ct_expected())


def test_pd_node_computes_b_max_at_startup(localhost):
    h = Harness(PdControllerNode, {})
    try:
        wc = dynamics.worst_case_inertia(load_model('default'))
        assert np.array_equal(h.node.controller.b_max, wc.b_max)
        kp, kd = laws.pd_gains(wc.b_max, 50.0, 1.0)
        h.send_reference(0)
        h.send_state(0)
        check_one_answer(h, 0, laws.pd(Q, QD, Q_D, kp, kd))
    finally:
        h.close()


def _executable(name):
    prefix = os.environ.get('COLCON_PREFIX_PATH', '').split(os.pathsep)[0]
    path = os.path.join(prefix, 'davinci_control', 'lib', 'davinci_control', name)
    if not os.path.exists(path):
        pytest.skip(f'{path} not installed (run scripts/setup.sh)')
    return path


@pytest.mark.parametrize('name,sig', [('pd_controller_node', signal.SIGINT),
                                      ('computed_torque_node', signal.SIGTERM)])
def test_exit_zero_on_signal(name, sig):
    env = dict(os.environ, ROS_DOMAIN_ID=str(SUBPROCESS_DOMAIN_ID),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    proc = subprocess.Popen([_executable(name), '--ros-args', '-p', 'mode:=realtime'],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    lines = []
    end = time.monotonic() + 30.0
    try:
        while time.monotonic() < end:
            line = proc.stdout.readline()
            if not line:
                break
            lines.append(line)
            if 'ready' in line:
                break
        assert any('ready' in ln for ln in lines), ''.join(lines)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=10.0)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = ''.join(lines) + out
    assert proc.returncode == 0, text
    assert 'Traceback' not in text
    assert 'phase margin' in text    # the start-up report was logged


def test_bad_configuration_exits_2_without_traceback():
    env = dict(os.environ, ROS_DOMAIN_ID=str(SUBPROCESS_DOMAIN_ID),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    for args in (['-p', 'model:=no_such_preset'], ['-p', 'natural_frequency_hz:=[1.0, 2.0]']):
        proc = subprocess.run([_executable('pd_controller_node'), '--ros-args'] + args,
                              env=env, capture_output=True, text=True, timeout=30.0)
        text = proc.stdout + proc.stderr
        assert proc.returncode == 2, text
        assert 'cannot start' in text and 'Traceback' not in text
