"""A test action server that dies in the middle of its first goal: the process exits.

    python tests/helpers/ros/dying_server.py --prefix /t123 --record /tmp/record.jsonl

``PREFIX/fib_die`` (test_msgs/action/Fibonacci) accepts a goal, records it, and a moment later
the process ends with ``os._exit`` (no cleanup, no result), as a crashed driver would.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time

import rclpy
from rclpy.action import ActionServer
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from test_msgs.action import Fibonacci


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--record", required=True)
    args = ap.parse_args()
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("pnpy_test_dying_server", context=context)

    def execute(handle):
        with open(args.record, "a", encoding="utf-8") as f:
            f.write(json.dumps({"t": time.time(), "server": "fib_die", "goal": handle.request.order}) + "\n")
        time.sleep(0.3)
        os._exit(17)

    ActionServer(node, Fibonacci, f"{args.prefix.rstrip('/')}/fib_die", execute)
    executor = MultiThreadedExecutor(num_threads=2, context=context)
    executor.add_node(node)
    threading.Thread(target=executor.spin, daemon=True).start()
    print("READY", flush=True)
    threading.Event().wait(120)  # never reached in a test: the first goal ends the process
    return 0


if __name__ == "__main__":
    sys.exit(main())
