"""
A node publishing the graph's topics with deterministic content, for tests and benchmarks.

It stands in for plant, trajectory and controller when exercising the recorder: every
message of step k is a pure function of k (stamp t_k = k * period_ns), published with
the QoS of docs/interfaces.md.
"""

import math
import time

from davinci_dynamics import ros_interfaces as ri
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

JOINT_NAMES = ('yaw', 'pitch', 'insertion')
STEP_TOPICS = ('/clock', 'joint_states', 'tip_pose', 'reference', 'reference_pose',
               'effort_command')


class FakeGraphPublisher(Node):
    """
    Publish the graph's topics as pure functions of the step index.

    /clock, joint_states, tip_pose, reference, reference_pose, effort_command and
    diagnostics per step; the latched reference_path once.
    """

    def __init__(self, name='fake_graph', *, period_ns=1_000_000, diagnostics_every=100,
                 **kwargs):
        """Create the publishers; ``period_ns`` is the step period in ns."""
        super().__init__(name, **kwargs)
        self.period_ns = int(period_ns)
        self.diagnostics_every = int(diagnostics_every)
        stream = ri.STREAM_QOS
        self.pubs = {
            '/clock': self.create_publisher(Clock, ri.CLOCK, ri.CLOCK_QOS),
            'joint_states': self.create_publisher(JointState, ri.JOINT_STATES, stream),
            'tip_pose': self.create_publisher(PoseStamped, ri.TIP_POSE, stream),
            'reference': self.create_publisher(JointTrajectory, ri.REFERENCE, stream),
            'reference_pose': self.create_publisher(PoseStamped, ri.REFERENCE_POSE, stream),
            'effort_command': self.create_publisher(JointState, ri.EFFORT_COMMAND, stream),
            'diagnostics': self.create_publisher(DiagnosticArray, ri.DIAGNOSTICS,
                                                 ri.DIAGNOSTICS_QOS),
            'reference_path': self.create_publisher(Path, ri.REFERENCE_PATH, ri.LATCHED_QOS),
        }
        self.counts = dict.fromkeys(self.pubs, 0)

    @staticmethod
    def state(k):
        """Return deterministic (q, q̇, τ, q_d) lists of step k."""
        s = 1e-3 * k
        q = [0.1 * math.sin(s), 0.05 * math.cos(s), 0.1 + 0.01 * s]
        qd = [0.1 * math.cos(s), -0.05 * math.sin(s), 0.01]
        tau = [math.sin(3 * s), math.cos(3 * s), -1.0 + s]
        q_d = [x + 1e-3 for x in q]
        return q, qd, tau, q_d

    def step_messages(self, k):
        """Return [(topic key, message)] of step k in publication order."""
        t_ns = k * self.period_ns
        q, qd, tau, q_d = self.state(k)
        clock = Clock()
        clock.clock = ri.ns_to_stamp(t_ns)
        tip, goal = PoseStamped(), PoseStamped()
        for msg, p in ((tip, q), (goal, q_d)):
            msg.header.stamp = ri.ns_to_stamp(t_ns)
            msg.header.frame_id = 'base'
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = p
            msg.pose.orientation.w = 1.0
        out = [('/clock', clock),
               ('joint_states', ri.joint_state_msg(t_ns, JOINT_NAMES, q, qd, tau)),
               ('tip_pose', tip),
               ('reference', ri.reference_msg(t_ns, JOINT_NAMES, q_d, [0.0] * 3, [0.0] * 3)),
               ('reference_pose', goal),
               ('effort_command', ri.effort_command_msg(t_ns, JOINT_NAMES, tau))]
        if self.diagnostics_every and k % self.diagnostics_every == 0:
            out.append(('diagnostics', self.diagnostics_msg(t_ns, k)))
        return out

    def diagnostics_msg(self, t_ns, k):
        """Return the plant-like DiagnosticArray of step k (saturation_count = k // 10)."""
        msg = DiagnosticArray()
        msg.header.stamp = ri.ns_to_stamp(t_ns)
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name='plant_node: lockstep',
                                  message='ok', hardware_id='plant')
        status.values = [KeyValue(key='saturation_count', value=str(k // 10)),
                         KeyValue(key='step', value=str(k))]
        msg.status = [status]
        return msg

    def publish_step(self, k):
        """Publish every message of step k; return how many were published."""
        messages = self.step_messages(k)
        for topic, msg in messages:
            self.pubs[topic].publish(msg)
            self.counts[topic] += 1
        return len(messages)

    def path_message(self, t_ns=0, points=20):
        """Return the nav_msgs/Path published once (latched)."""
        msg = Path()
        msg.header.stamp = ri.ns_to_stamp(t_ns)
        msg.header.frame_id = 'base'
        for i in range(points):
            pose = PoseStamped()
            pose.header = msg.header
            pose.pose.position.x = 0.01 * i
            pose.pose.orientation.w = 1.0
            msg.poses.append(pose)
        return msg

    def publish_path(self, t_ns=0):
        """Publish the latched reference_path once."""
        self.pubs['reference_path'].publish(self.path_message(t_ns))
        self.counts['reference_path'] += 1

    def wait_for_subscribers(self, spin, topics=None, timeout_s=10.0):
        """Call ``spin()`` until every publisher in ``topics`` has a subscriber; return bool."""
        topics = list(self.pubs) if topics is None else topics
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if all(self.pubs[t].get_subscription_count() > 0 for t in topics):
                return True
            spin()
        return False
