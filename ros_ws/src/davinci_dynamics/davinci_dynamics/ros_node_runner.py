"""
Run one node as a process: context, executor loop, signals, clean shutdown, exit code.

Uses the EventsExecutor in a spin_once loop (plain spin() of that executor busy-waits on
this platform).  SIGINT and SIGTERM only set a stop flag that the loop checks between
spin_once calls (an exception raised asynchronously inside the executor's native
callbacks can abort the process); the loop then ends and the node is destroyed without a
traceback.  A node may set `done = True` and `exit_code` to end the
process by itself (the plant does at the end of its run).
"""

import signal
import sys
import threading
import time

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.experimental import EventsExecutor


def spin_until_done(node, executor, context, stop=None, poll_s=0.05, linger_s=0.3):
    """
    Spin executor until node.done is set, stop (an Event) is set or the context ends.

    After node.done, keep spinning for linger_s so that reliable messages published last
    (the final state, diagnostics) reach their subscribers before the node is destroyed.
    """
    stop = stop or threading.Event()
    while context.ok() and not stop.is_set() and not getattr(node, 'done', False):
        executor.spin_once(timeout_sec=poll_s)
    if stop.is_set():
        return
    end = time.monotonic() + linger_s
    while context.ok() and time.monotonic() < end:
        executor.spin_once(timeout_sec=0.01)


def run_node(node_class, args=None, stop=None):
    """
    Create node_class(context=...), spin it, shut down; return the process exit code.

    stop: a threading.Event that ends the loop (set by the signal handlers of main_for).
    """
    context = rclpy.Context()
    rclpy.init(args=args, context=context)
    node = None
    exit_code = 0
    try:
        node = node_class(context=context)
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        try:
            spin_until_done(node, executor, context, stop)
        finally:
            executor.shutdown()
        exit_code = int(getattr(node, 'exit_code', 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        exit_code = int(getattr(node, 'exit_code', 0)) if node is not None else 0
    except SystemExit as exc:
        exit_code = exc.code if isinstance(exc.code, int) else 1
    finally:
        if node is not None:
            close = getattr(node, 'close', None)
            if close is not None:
                close()
            node.destroy_node()
        if context.ok():
            context.shutdown()
    return exit_code


def main_for(node_class):
    """
    Return a console-script main() that runs node_class and exits with its code.

    rclpy installs no signal handlers for a non-default context, and a shell starts
    background jobs with SIGINT ignored: SIGINT and SIGTERM are both installed here and
    end in the same clean shutdown, exit code 0 (or the node's own exit_code).
    """
    def main(args=None):
        stop = threading.Event()
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.set())
        sys.exit(run_node(node_class, args if args is not None else sys.argv, stop))
    return main
