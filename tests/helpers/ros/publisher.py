"""A test publisher, run as a separate process: condition and engagement topics at a fixed rate.

    python tests/helpers/ros/publisher.py --bool /t1/person=true --battery /t1/battery=0.1 \
        --float /t1/engagement=0.9 --image /t1/camera=rgb8 --rate 20

* ``--bool TOPIC=true|false``: std_msgs/Bool
* ``--battery TOPIC=FRACTION``: sensor_msgs/BatteryState with that ``percentage``
* ``--float TOPIC=VALUE``: std_msgs/Float32 (an engagement detector's output)
* ``--image TOPIC=ENCODING``: a small sensor_msgs/Image (bgr8, rgb8 or mono8)
* ``--text TOPIC=WORD``: std_msgs/String (an event name), published every period

``--seconds S`` stops publishing after S seconds (the process stays, silent, until killed), so a
test can watch a condition go stale. SIGTERM/SIGINT end it cleanly.
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
import time

import rclpy
from rclpy.context import Context
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import BatteryState, Image
from std_msgs.msg import Bool, Float32, String


def _pairs(items: list[str]) -> list[tuple[str, str]]:
    return [tuple(item.split("=", 1)) for item in items]  # type: ignore[misc]


def main() -> int:
    ap = argparse.ArgumentParser()
    for kind in ("bool", "battery", "float", "image", "text"):
        ap.add_argument(f"--{kind}", action="append", default=[], metavar="TOPIC=VALUE")
    ap.add_argument("--rate", type=float, default=20.0)
    ap.add_argument("--seconds", type=float, default=0.0)
    args = ap.parse_args()
    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("pnpy_test_publisher", context=context)
    messages = []
    for topic, value in _pairs(args.bool):
        messages.append((node.create_publisher(Bool, topic, 10), Bool(data=value.lower() == "true")))
    for topic, value in _pairs(args.battery):
        messages.append((node.create_publisher(BatteryState, topic, 10), BatteryState(percentage=float(value))))
    for topic, value in _pairs(args.float):
        messages.append((node.create_publisher(Float32, topic, 10), Float32(data=float(value))))
    for topic, value in _pairs(args.text):
        messages.append((node.create_publisher(String, topic, 10), String(data=value)))
    for topic, encoding in _pairs(args.image):
        channels = 1 if encoding == "mono8" else 3
        img = Image(height=24, width=32, encoding=encoding, step=32 * channels)
        img.data = bytes((i * 7) % 256 for i in range(24 * 32 * channels))
        messages.append((node.create_publisher(Image, topic, 10), img))
    stop = threading.Event()
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda *_: stop.set())
    print("READY", flush=True)
    t0 = time.monotonic()
    while not stop.wait(1.0 / args.rate):
        if args.seconds and time.monotonic() - t0 > args.seconds:
            continue
        for pub, msg in messages:
            pub.publish(msg)
    node.destroy_node()
    rclpy.try_shutdown(context=context)
    return 0


if __name__ == "__main__":
    sys.exit(main())
