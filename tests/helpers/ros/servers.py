"""Test ROS 2 servers, run as a separate process: action servers and services with known behaviour.

    python tests/helpers/ros/servers.py --prefix /t123 --record /tmp/record.jsonl

Under ``PREFIX`` (all ``test_msgs/action/Fibonacci`` or ``std_srvs/srv/Trigger``):

* ``fib_ok``: succeeds with the first ``order`` Fibonacci numbers, sending one feedback per number
  (every 20 ms; ``fib_slow``: every 100 ms); both accept a cancel;
* ``fib_abort``: aborts; ``fib_reject``: rejects every goal;
* ``fib_hang``: never finishes; it accepts a cancel, records it and ends the goal as canceled;
* ``trigger_ok`` / ``trigger_fail``: answer success true / false ("the screen is off");
* ``screen`` (a std_msgs/String subscription): records what it receives.

Every goal, cancel and message is appended to RECORD as one JSON line, so the test can see what
the servers saw. ``READY`` is printed once everything is created; SIGTERM/SIGINT end it cleanly.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
import threading
import time

import rclpy
from rclpy.action import ActionServer, CancelResponse, GoalResponse
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, MultiThreadedExecutor
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String
from std_srvs.srv import Trigger
from test_msgs.action import Fibonacci


class Recorder:
    def __init__(self, path: str) -> None:
        self._lock = threading.Lock()
        self._file = open(path, "a", encoding="utf-8")

    def __call__(self, **entry: object) -> None:
        with self._lock:
            self._file.write(json.dumps({"t": time.time(), **entry}) + "\n")
            self._file.flush()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--prefix", required=True)
    ap.add_argument("--record", required=True)
    args = ap.parse_args()
    record = Recorder(args.record)
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("pnpy_test_servers", context=context)
    group = ReentrantCallbackGroup()
    p = args.prefix.rstrip("/")
    stop = threading.Event()

    def fibonacci(name: str, period: float):
        return lambda handle: fib(handle, name, period)

    def fib(handle, name: str, period: float):
        order = handle.request.order
        record(server=name, goal=order)
        seq = [0, 1]
        for i in range(max(0, order)):
            if handle.is_cancel_requested:
                handle.canceled()
                record(server=name, canceled=order)
                return Fibonacci.Result()
            fb = Fibonacci.Feedback()
            fb.sequence = seq[: i + 1] if i < 2 else seq
            handle.publish_feedback(fb)
            if i >= 1:
                seq.append((seq[-1] + seq[-2]) % 2**31)  # stays an int32
            time.sleep(period)
        handle.succeed()
        result = Fibonacci.Result()
        result.sequence = seq[: max(order, 0)]
        return result

    def fib_abort(handle):
        record(server="fib_abort", goal=handle.request.order)
        time.sleep(0.05)
        handle.abort()
        return Fibonacci.Result()

    def fib_hang(handle):
        record(server="fib_hang", goal=handle.request.order)
        while not handle.is_cancel_requested and not stop.is_set():
            time.sleep(0.02)
        if handle.is_cancel_requested:
            handle.canceled()
            record(server="fib_hang", canceled=handle.request.order)
        return Fibonacci.Result()

    def accept_cancel(handle):
        record(server="cancel_request")
        return CancelResponse.ACCEPT

    servers = [
        ActionServer(
            node,
            Fibonacci,
            f"{p}/fib_ok",
            fibonacci("fib_ok", 0.02),
            callback_group=group,
            cancel_callback=accept_cancel,
        ),
        ActionServer(
            node,
            Fibonacci,
            f"{p}/fib_slow",
            fibonacci("fib_slow", 0.1),
            callback_group=group,
            cancel_callback=accept_cancel,
        ),
        ActionServer(node, Fibonacci, f"{p}/fib_abort", fib_abort, callback_group=group),
        ActionServer(node, Fibonacci, f"{p}/fib_hang", fib_hang, callback_group=group, cancel_callback=accept_cancel),
        ActionServer(
            node,
            Fibonacci,
            f"{p}/fib_reject",
            lambda h: Fibonacci.Result(),
            goal_callback=lambda goal: (record(server="fib_reject", goal=goal.order), GoalResponse.REJECT)[1],
            callback_group=group,
        ),
    ]

    def trigger(ok: bool, name: str):
        def answer(request, response):
            record(server=name)
            response.success = ok
            response.message = "done" if ok else "the screen is off"
            return response

        return answer

    node.create_service(Trigger, f"{p}/trigger_ok", trigger(True, "trigger_ok"), callback_group=group)
    node.create_service(Trigger, f"{p}/trigger_fail", trigger(False, "trigger_fail"), callback_group=group)
    node.create_subscription(
        String, f"{p}/screen", lambda m: record(server="screen", data=m.data), 10, callback_group=group
    )

    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    executor = MultiThreadedExecutor(num_threads=6, context=context)
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, daemon=True)
    spinner.start()
    print("READY", flush=True)
    stop.wait()
    for server in servers:
        server.destroy()
    try:
        executor.shutdown(timeout_sec=2.0)
    except ExternalShutdownException:
        pass
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return 0


if __name__ == "__main__":
    sys.exit(main())
