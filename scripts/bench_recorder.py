#!/usr/bin/env python3
"""
Benchmark the recorder: messages/s written by recorder_node running as its own process.

The graph publishes about 5 messages per 1 ms step, i.e. 5000 messages/s at 1 kHz in
real time.  This script publishes the graph's topics (FakeGraphPublisher: /clock,
joint_states, tip_pose, reference, reference_pose, effort_command, diagnostics) N times
at each target rate ("max": as fast as this process can), stops the recorder with
SIGINT and counts what the bag holds.

Usage (after scripts/setup.sh):
    source .venv/bin/activate && source ros_ws/install/setup.bash
    python scripts/bench_recorder.py [--messages 30000] [--rates 5000,10000,max]
                                     [--storage mcap]
"""

import argparse
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

ROOT = Path(__file__).resolve().parents[1]
RECORDER = ROOT / 'ros_ws/install/davinci_experiments/lib/davinci_experiments/recorder_node'
DOMAIN_ID = 69


def run_trial(node, executor, messages, rate, storage, bag):
    """Record ``messages`` published at ``rate`` msgs/s (0: unpaced); return a result dict."""
    from rosbags.highlevel import AnyReader

    env = dict(os.environ, ROS_DOMAIN_ID=str(DOMAIN_ID),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    proc = subprocess.Popen([str(RECORDER), '--ros-args', '-p', f'output_dir:={bag}',
                             '-p', f'storage:={storage}', '-p', 'roll_period_s:=2.0'],
                            env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True)
    try:
        topics = [t for t in node.pubs if t != 'reference_path']
        if not node.wait_for_subscribers(lambda: executor.spin_once(timeout_sec=0.05),
                                         topics=topics, timeout_s=30):
            proc.kill()
            raise RuntimeError(f'recorder did not subscribe:\n{proc.communicate()[0]}')
        time.sleep(0.5)
        plan, k = [], 0
        while len(plan) < messages:
            plan.extend((node.pubs[t], m) for t, m in node.step_messages(k))
            k += 1
        plan = plan[:messages]
        published = {}
        for pub, _ in plan:
            published[pub.topic_name] = published.get(pub.topic_name, 0) + 1
        start = time.perf_counter()
        for i, (pub, msg) in enumerate(plan):
            pub.publish(msg)
            if rate:
                while time.perf_counter() - start < (i + 1) / rate:
                    pass
        elapsed = time.perf_counter() - start
        time.sleep(1.0)
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    if proc.returncode != 0:
        raise RuntimeError(f'recorder exited {proc.returncode}:\n{out}')
    with AnyReader([bag]) as reader:
        written = reader.message_count
        per_topic = {c.topic: c.msgcount for c in reader.connections}
    lost = {t: n - per_topic.get(t, 0) for t, n in published.items() if n != per_topic.get(t)}
    return {'rate': rate, 'published': messages, 'publish_rate': messages / elapsed,
            'written': written, 'lost': messages - written, 'lost_per_topic': lost}


def main(argv=None):
    """Run the benchmark and print one line per target rate."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--messages', type=int, default=30000)
    parser.add_argument('--rates', default='5000,10000,max',
                        help='comma-separated target publish rates in msgs/s, or max')
    parser.add_argument('--storage', default='mcap', choices=['mcap', 'sqlite3'])
    args = parser.parse_args(argv)
    os.environ['ROS_DOMAIN_ID'] = str(DOMAIN_ID)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from davinci_experiments.ros_fake_graph import FakeGraphPublisher

    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=DOMAIN_ID)
    node = FakeGraphPublisher('bench_publisher', context=ctx, diagnostics_every=100)
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(node)
    rates = [0 if r.strip() == 'max' else int(r) for r in args.rates.split(',')]
    print(f'recorder benchmark: {args.messages} messages per trial, storage {args.storage}, '
          f'{os.cpu_count()} cores; the graph at 1 kHz publishes ~5000 msgs/s')
    best = 0.0
    try:
        with tempfile.TemporaryDirectory() as workdir:
            for trial, rate in enumerate(rates):
                bag = Path(workdir) / f'bench_{trial}_{rate or "max"}'
                r = run_trial(node, executor, args.messages, rate, args.storage, bag)
                ok = r['lost'] == 0
                if ok:
                    best = max(best, r['publish_rate'])
                print(f'target {"max" if not rate else rate:>6} msgs/s: published at '
                      f'{r["publish_rate"]:8.0f} msgs/s, written {r["written"]}/'
                      f'{r["published"]}'
                      + ('' if ok else f'  LOST {r["lost"]} {r["lost_per_topic"]}'))
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    print(f'sustained without loss: {best:.0f} msgs/s written '
          f'({best / 5000:.1f}x the 5000 msgs/s of the graph at 1 kHz)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
