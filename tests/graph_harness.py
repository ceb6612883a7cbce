"""
Run the lockstep graph in one process (one EventsExecutor) and collect what it publishes.

Used by the integration tests: every node of the graph, built from the same parameter
dictionaries as `davinci_experiments.run_config` writes for run_sim.sh, plus a probe node
that records joint_states, effort_command and reference.
"""

import os
import time

import numpy as np
import rclpy
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from trajectory_msgs.msg import JointTrajectory

from davinci_control.computed_torque_node import ComputedTorqueNode
from davinci_control.pd_controller_node import PdControllerNode
from davinci_dynamics import ros_interfaces as ri
from davinci_dynamics.plant_node import PlantNode
from davinci_trajectory.trajectory_node import TrajectoryNode

NODE_CLASSES = {'plant_node': PlantNode, 'pd_controller_node': PdControllerNode,
                'computed_torque_node': ComputedTorqueNode, 'trajectory_node': TrajectoryNode}


def isolate_ros(domain_id):
    """Give this test process its own DDS domain, discovered on localhost only."""
    os.environ['ROS_DOMAIN_ID'] = str(domain_id)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


class Probe(Node):
    """Record every joint_states, effort_command and reference message with its values."""

    def __init__(self, **kwargs):
        super().__init__('probe', **kwargs)
        self.states, self.commands, self.references = [], [], []
        self.create_subscription(JointState, ri.JOINT_STATES, self._state, ri.STREAM_QOS)
        self.create_subscription(JointState, ri.EFFORT_COMMAND, self._command, ri.STREAM_QOS)
        self.create_subscription(JointTrajectory, ri.REFERENCE, self._reference, ri.STREAM_QOS)

    def _state(self, msg):
        self.states.append((ri.stamp_to_ns(msg.header.stamp), np.array(msg.position),
                            np.array(msg.velocity), np.array(msg.effort)))

    def _command(self, msg):
        self.commands.append((ri.stamp_to_ns(msg.header.stamp), np.array(msg.effort)))

    def _reference(self, msg):
        self.references.append(ri.reference_from_msg(msg))


def to_parameters(values):
    return [Parameter(k, value=v) for k, v in values.items()]


def run_graph(params, domain_id, wall_timeout_s=300.0, probe=True):
    """
    Run the graph of `params` ({node_name: parameters}) until the plant is done.

    Returns (plant_exit_code, probe or None, plant_node_counters dict).
    """
    isolate_ros(domain_id)
    context = rclpy.Context()
    rclpy.init(context=context)
    nodes = []
    try:
        plant_params = dict(params['plant_node'])
        if probe:
            plant_params['min_state_subscribers'] = 2
        for name, values in params.items():
            values = plant_params if name == 'plant_node' else values
            nodes.append(NODE_CLASSES[name](context=context,
                                            parameter_overrides=to_parameters(values)))
        probe_node = Probe(context=context) if probe else None
        if probe_node:
            nodes.append(probe_node)
        plant = nodes[list(params).index('plant_node')]
        executor = EventsExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        end = time.monotonic() + wall_timeout_s
        while not plant.done and time.monotonic() < end:
            executor.spin_once(timeout_sec=0.05)
        linger = time.monotonic() + 0.3
        while time.monotonic() < linger:
            executor.spin_once(timeout_sec=0.01)
        executor.shutdown()
        assert plant.done, f'graph did not finish within {wall_timeout_s} s'
        counters = {'rejected': dict(plant.rejected), 'answers': plant.answers,
                    'brake_events': plant.brake_events, 'overruns': plant.overruns,
                    'saturation_count': plant.plant.saturation_count.copy(),
                    'steps': plant.plant.k}
        return plant.exit_code, probe_node, counters
    finally:
        for node in nodes:
            node.destroy_node()
        context.shutdown()
