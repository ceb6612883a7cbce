"""
Benchmark the lockstep graph: steps per second in one process and across processes.

Prints, in one run: the offline closed loop (pure compute, no ROS), the lockstep graph in
one process (one EventsExecutor) and as separate processes (scripts/run_sim.sh, no
recorder), and the raw rclpy ping-pong rate (JointState there and back) in one process and
between two processes, as the transport limit. A lockstep step needs two round trips
(plant -> controller -> plant, with the trajectory node answering the clock in parallel).

Usage: scripts/bench_graph.sh [--steps N]
"""

import argparse
import os
from pathlib import Path
import platform
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'tests'))

PONG = r'''
import os, sys, rclpy
from rclpy.experimental import EventsExecutor
from sensor_msgs.msg import JointState
from davinci_dynamics import ros_interfaces as ri
ctx = rclpy.Context(); rclpy.init(context=ctx)
node = rclpy.create_node('pong', context=ctx)
pub = node.create_publisher(JointState, 'pong', ri.STREAM_QOS)
node.create_subscription(JointState, 'ping', pub.publish, ri.STREAM_QOS)
ex = EventsExecutor(context=ctx); ex.add_node(node)
print('ready', flush=True)
try:
    while ctx.ok():
        ex.spin_once(timeout_sec=0.1)
except KeyboardInterrupt:
    pass
'''


def machine():
    """Return a one-line description of this machine."""
    cpu = 'unknown CPU'
    try:
        for line in open('/proc/cpuinfo'):
            if line.startswith('model name'):
                cpu = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    return f'{cpu}, {os.cpu_count()} cores, Python {platform.python_version()}, ' \
           f'numpy {np.__version__}'


def bench_offline(steps):
    """Return steps/s of the pure closed loop (CT, default suture)."""
    from davinci_experiments.closed_loop import simulate
    from davinci_experiments.run_config import RunSpec, build_offline, node_parameters
    params = node_parameters(RunSpec(controller='ct', record=False, duration_s=steps * 1e-3))
    plant, ctl, ref, duration = build_offline(params)
    start = time.perf_counter()
    simulate(plant, ctl, ref, duration)
    return steps / (time.perf_counter() - start)


def bench_in_process(steps, domain):
    """Return steps/s of the lockstep graph in one process (from t = 0 to the end)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    import graph_harness
    from davinci_experiments.run_config import RunSpec, node_parameters
    graph_harness.isolate_ros(domain)
    params = node_parameters(RunSpec(controller='ct', record=False, duration_s=steps * 1e-3))
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    nodes = [graph_harness.NODE_CLASSES[n](
        context=ctx, parameter_overrides=graph_harness.to_parameters(v))
        for n, v in params.items()]
    plant = nodes[0]
    ex = EventsExecutor(context=ctx)
    for n in nodes:
        ex.add_node(n)
    while not plant.started:
        ex.spin_once(timeout_sec=0.01)
    start = time.perf_counter()
    while not plant.done:
        ex.spin_once(timeout_sec=0.05)
    elapsed = time.perf_counter() - start
    ex.shutdown()
    for n in nodes:
        n.destroy_node()
    ctx.shutdown()
    return plant.plant.k / elapsed


def bench_multi_process(steps, domain):
    """Return steps/s of scripts/run_sim.sh (no recorder), from the plant's own log."""
    with tempfile.TemporaryDirectory() as tmp:
        proc = subprocess.run(
            [str(ROOT / 'scripts' / 'run_sim.sh'), '--controller', 'ct', '--no-record',
             '--duration', str(steps * 1e-3), '--out', tmp, '--domain-id', str(domain)],
            capture_output=True, text=True)
        if proc.returncode != 0:
            raise RuntimeError(proc.stderr)
        log = (Path(tmp) / 'logs' / 'plant_node.log').read_text()
    times = {what: float(t) for t, what in
             re.findall(r'\[(\d+\.\d+)\] \[plant_node\]: (peers matched|finished)', log)}
    return steps / (times['finished'] - times['peers matched'])


def bench_ping_pong(rounds, domain, separate_process):
    """Return round trips/s of a JointState ping-pong (one process or two)."""
    import rclpy
    from rclpy.experimental import EventsExecutor
    from sensor_msgs.msg import JointState
    from davinci_dynamics import ros_interfaces as ri
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    node = rclpy.create_node('ping', context=ctx)
    ex = EventsExecutor(context=ctx)
    child = None
    if separate_process:
        child = subprocess.Popen([sys.executable, '-c', PONG], stdout=subprocess.PIPE, text=True)
        child.stdout.readline()
    else:
        pong = rclpy.create_node('pong', context=ctx)
        echo = pong.create_publisher(JointState, 'pong', ri.STREAM_QOS)
        pong.create_subscription(JointState, 'ping', echo.publish, ri.STREAM_QOS)
        ex.add_node(pong)
    pub = node.create_publisher(JointState, 'ping', ri.STREAM_QOS)
    got = []
    node.create_subscription(JointState, 'pong', got.append, ri.STREAM_QOS)
    ex.add_node(node)
    while pub.get_subscription_count() < 1 or len(node.get_publishers_info_by_topic('pong')) < 1:
        ex.spin_once(timeout_sec=0.01)
    time.sleep(0.3)
    msg = ri.joint_state_msg(0, ['yaw', 'pitch', 'insertion'], [0.0] * 3, [0.0] * 3, [0.0] * 3)
    start = time.perf_counter()
    for i in range(rounds):
        target = len(got) + 1
        pub.publish(msg)
        while len(got) < target:
            ex.spin_once(timeout_sec=1.0)
    rate = rounds / (time.perf_counter() - start)
    if child is not None:
        child.kill()   # the echo process holds nothing worth a clean shutdown
        child.wait(timeout=10)
    ex.shutdown()
    node.destroy_node()
    ctx.shutdown()
    return rate


def main():
    """Run every measurement and print the figures."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--rounds', type=int, default=3000)
    args = ap.parse_args()
    print(f'machine: {machine()}')
    print(f'lockstep graph, computed torque on the default suture, T = 1 ms, '
          f'{args.steps} steps')
    offline = bench_offline(args.steps)
    inproc = bench_in_process(args.steps, 97)
    multi = bench_multi_process(args.steps, 98)
    pp_in = bench_ping_pong(args.rounds, 99, separate_process=False)
    pp_multi = bench_ping_pong(args.rounds, 99, separate_process=True)
    rows = [('offline closed loop (no ROS)', offline),
            ('graph, one process', inproc), ('graph, one process per node', multi)]
    print(f'{"":34} {"steps/s":>10} {"real-time factor at 1 kHz":>26}')
    for name, rate in rows:
        print(f'{name:34} {rate:10.0f} {rate / 1000.0:26.3f}')
    print(f'rclpy ping-pong, one process:      {pp_in:10.0f} round trips/s '
          f'({1e6 / pp_in:.0f} us each)')
    print(f'rclpy ping-pong, two processes:    {pp_multi:10.0f} round trips/s '
          f'({1e6 / pp_multi:.0f} us each)')
    print(f'transport limit for a lockstep step (2 round trips): one process '
          f'{pp_in / 2:.0f} steps/s, processes {pp_multi / 2:.0f} steps/s')
    print(f'graph / transport limit: one process {inproc / (pp_in / 2):.2f}, '
          f'processes {multi / (pp_multi / 2):.2f}')


if __name__ == '__main__':
    main()
