"""The test side of the ROS tests: an rclpy node in the pytest process that watches and drives
a pnpy node running in another process.

It subscribes to the pnpy node's ``~/events``, ``~/status``, ``~/outcome`` and to
``pnp/currentActivePlaces``, publishes to its control topics and calls its ``~/stop`` service.
Everything runs on its own rclpy context and domain, spun by a background thread; ``close()``
tears it down. Waiting helpers take a timeout only as a safety limit.
"""

from __future__ import annotations

import json
import threading
import time
from collections.abc import Callable
from typing import Any

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String
from std_srvs.srv import Trigger

LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Observer:
    """Watches and drives the pnpy node called ``name`` (see the module docstring)."""

    def __init__(self, domain_id: int, name: str) -> None:
        self.name = name
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id, signal_handler_options=SignalHandlerOptions.NO)
        self.node = rclpy.create_node(f"observer_{name}", context=self.context)
        self._cond = threading.Condition()
        self.events: list[dict[str, Any]] = []
        self.status: list[dict[str, Any]] = []
        self.outcomes: list[dict[str, Any]] = []
        self.places: list[str] = []
        base = f"/{name}"
        self._subs = [
            self.node.create_subscription(
                String, f"{base}/events", lambda m: self._add(self.events, json.loads(m.data)), 200
            ),
            self.node.create_subscription(
                String, f"{base}/status", lambda m: self._add(self.status, json.loads(m.data)), LATCHED
            ),
            self.node.create_subscription(
                String, f"{base}/outcome", lambda m: self._add(self.outcomes, json.loads(m.data)), LATCHED
            ),
            self.node.create_subscription(
                String, "/pnp/currentActivePlaces", lambda m: self._add(self.places, m.data), 50
            ),
        ]
        self._pubs: dict[str, Any] = {}
        self._stop = self.node.create_client(Trigger, f"{base}/stop")
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._thread = threading.Thread(target=self.executor.spin, daemon=True)
        self._thread.start()

    def _add(self, into: list[Any], item: Any) -> None:
        with self._cond:
            into.append(item)
            self._cond.notify_all()

    def wait_for(self, predicate: Callable[[], Any], timeout: float = 30.0, what: str = "a condition") -> Any:
        """Wait until ``predicate()`` is truthy (checked whenever a message arrives)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                value = predicate()
                if value:
                    return value
                left = deadline - time.monotonic()
                if left <= 0:
                    raise AssertionError(f"timed out after {timeout} s waiting for {what}")
                self._cond.wait(min(left, 0.1))

    def event(self, kind: str, **match: Any) -> Callable[[], dict[str, Any] | None]:
        """A predicate: the first event of ``kind`` whose fields equal ``match``."""

        def find() -> dict[str, Any] | None:
            for e in self.events:
                if e.get("event") == kind and all(e.get(k) == v for k, v in match.items()):
                    return e
            return None

        return find

    def publish(self, topic: str, text: str) -> None:
        pub = self._pubs.get(topic)
        if pub is None:
            pub = self._pubs[topic] = self.node.create_publisher(String, topic, 10)
        self.wait_for(lambda: pub.get_subscription_count() > 0, 20.0, f"a subscriber on {topic}")
        pub.publish(String(data=text))

    def publish_until(
        self,
        topic: str,
        text: str,
        predicate: Callable[[], Any],
        timeout: float = 30.0,
        what: str = "",
        every: float = 0.3,
    ) -> Any:
        """Publish ``text`` every ``every`` s until ``predicate()`` holds: a message sent while the
        middleware is still matching a new node's endpoints can be lost, a request repeated is not."""
        deadline = time.monotonic() + timeout
        while True:
            self.publish(topic, text)
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"timed out after {timeout} s waiting for {what or predicate}")
            try:
                return self.wait_for(predicate, min(every, left), what)
            except AssertionError:
                continue

    def call_stop(self, timeout: float = 20.0) -> Any:
        """Call the pnpy node's ``~/stop`` service; returns the response."""
        if not self._stop.wait_for_service(timeout_sec=timeout):
            raise AssertionError(f"/{self.name}/stop did not appear")
        future = self._stop.call_async(Trigger.Request())
        self.wait_for(future.done, timeout, "the stop response")
        return future.result()

    def close(self) -> None:
        try:
            self.executor.shutdown(timeout_sec=2.0)
        finally:
            self.node.destroy_node()
            rclpy.try_shutdown(context=self.context)
            self._thread.join(timeout=2.0)
