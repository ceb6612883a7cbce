"""trajectory_node in-process: references per /clock tick, latched path, exit codes."""

import os
import signal
import subprocess
import time

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from davinci_dynamics import ros_interfaces as rif   # noqa: E402
from davinci_trajectory.trajectory_node import TrajectoryNode   # noqa: E402
from geometry_msgs.msg import PoseStamped   # noqa: E402
from nav_msgs.msg import Path as PathMsg   # noqa: E402
import numpy as np   # noqa: E402
import pytest   # noqa: E402
import rclpy   # noqa: E402
from rclpy.context import Context   # noqa: E402
from rclpy.executors import SingleThreadedExecutor   # noqa: E402
from rclpy.parameter import Parameter   # noqa: E402
from rosgraph_msgs.msg import Clock   # noqa: E402
from trajectory_msgs.msg import JointTrajectory   # noqa: E402

DOMAIN_ID = 74


@pytest.fixture
def ros():
    """Yield (context, executor) on a private domain; tear everything down afterwards."""
    context = Context()
    rclpy.init(context=context, domain_id=DOMAIN_ID)
    executor = SingleThreadedExecutor(context=context)
    nodes = []
    yield context, executor, nodes
    for node in nodes:
        executor.remove_node(node)
        node.destroy_node()
    executor.shutdown()
    rclpy.shutdown(context=context)


def spin_until(executor, predicate, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


def test_references_per_clock_tick_and_latched_path(ros):
    context, executor, nodes = ros
    node = TrajectoryNode(context=context, parameter_overrides=[
        Parameter('time_law', value='rest_at_corners'),
        Parameter('path_samples', value=60),
        Parameter('preflight_samples', value=801)])
    tester = rclpy.create_node('trajectory_tester', context=context)
    nodes += [node, tester]
    executor.add_node(node)
    executor.add_node(tester)
    references, poses = [], []
    clock_pub = tester.create_publisher(Clock, rif.CLOCK, rif.CLOCK_QOS)
    tester.create_subscription(JointTrajectory, rif.REFERENCE, references.append,
                               rif.STREAM_QOS)
    tester.create_subscription(PoseStamped, rif.REFERENCE_POSE, poses.append, rif.STREAM_QOS)
    assert spin_until(executor, lambda: (clock_pub.get_subscription_count() >= 1
                                         and node._pub_ref.get_subscription_count() >= 1
                                         and node._pub_pose.get_subscription_count() >= 1))
    ticks = [0, 1_000_000, 2_345_678_901, 2_345_678_901, 9_999_000_000, 12_000_000_000]
    for t_ns in ticks:
        clock_pub.publish(Clock(clock=rif.ns_to_stamp(t_ns)))
    assert spin_until(executor, lambda: len(references) >= len(ticks)
                      and len(poses) >= len(ticks))
    assert [rif.stamp_to_ns(m.header.stamp) for m in references] == ticks
    assert [rif.stamp_to_ns(m.header.stamp) for m in poses] == ticks
    for msg, pose, t_ns in zip(references, poses, ticks):
        t_k, q, qd, qdd = rif.reference_from_msg(msg)
        assert msg.joint_names == ['yaw', 'pitch', 'insertion']
        q_e, qd_e, qdd_e = node.reference.sample(rif.ns_to_seconds(t_ns))
        np.testing.assert_array_equal(q, q_e)        # bit for bit through CDR
        np.testing.assert_array_equal(qd, qd_e)
        np.testing.assert_array_equal(qdd, qdd_e)
        p_e, _ = node.reference.pose(rif.ns_to_seconds(t_ns))
        assert pose.header.frame_id == 'base'
        np.testing.assert_array_equal(
            [pose.pose.position.x, pose.pose.position.y, pose.pose.position.z], p_e)
    # The republished tick gave the same reference.
    assert references[2].points[0].positions.tolist() == \
        references[3].points[0].positions.tolist()
    assert references[2].points[0].accelerations.tolist() == \
        references[3].points[0].accelerations.tolist()
    # After t_f the reference holds the end at rest.
    assert np.all(np.array(references[-1].points[0].velocities) == 0.0)

    # A subscriber that joins late still receives the latched path.
    paths = []
    late = rclpy.create_node('late_viewer', context=context)
    nodes.append(late)
    executor.add_node(late)
    late.create_subscription(PathMsg, rif.REFERENCE_PATH, paths.append, rif.LATCHED_QOS)
    assert spin_until(executor, lambda: len(paths) >= 1)
    path = paths[0]
    assert path.header.frame_id == 'base'
    assert len(path.poses) >= 60
    p0, _ = node.reference.pose(0.0)
    first = path.poses[0].pose.position
    np.testing.assert_allclose([first.x, first.y, first.z], p0, atol=1e-15)
    last = path.poses[-1]
    assert rif.stamp_to_ns(last.header.stamp) == 10_000_000_000
    assert node.ticks == len(ticks)


def executable():
    from ament_index_python.packages import get_package_prefix
    return os.path.join(get_package_prefix('davinci_trajectory'), 'lib', 'davinci_trajectory',
                        'trajectory_node')


def node_env():
    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID + 1),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', PYTHONUNBUFFERED='1')
    return env


def test_refused_path_exits_2_before_publishing():
    proc = subprocess.run([executable(), '--ros-args', '-p', 'path_preset:=seed'],
                          env=node_env(), capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    output = proc.stdout + proc.stderr
    assert 'refusing to start' in output and 'sub-path 1 (line)' in output
    assert 'Traceback' not in output


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_exits_0_cleanly(sig):
    proc = subprocess.Popen([executable()], env=node_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        output = ''
        deadline = time.monotonic() + 30
        while 'pre-flight passed' not in output and time.monotonic() < deadline:
            line = proc.stdout.readline()
            if not line:
                break
            output += line
        assert 'pre-flight passed' in output, output
        proc.send_signal(sig)
        rest, _ = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output + rest
    assert 'Traceback' not in output + rest
