"""Guard atoms from ROS: topic conditions, goal feedback, and events from a String topic.

* `TopicConditions`: each configured atom is a test on the latest message of a topic
  (``/battery.percentage < 0.2``). It is unknown until a message came, and again once the
  message is older than the atom's staleness limit. Several atoms may share one topic (one
  subscription).
* `FeedbackBoard`: ``<action>.feedback.<field>`` (a boolean field) and
  ``<action>.feedback.<field><OP><number>`` (``goto_A.feedback.distance_remaining<0.5``) read the
  latest feedback of a running ROS action goal, by the executable's full name or, when no running
  executable has that name, by its action part. Unknown while no feedback has come.
* `EventTopic`: every ``std_msgs/String`` message is an event name (PNP's ``pnp/conditionEvent``
  strings: the message is the atom), posted to the knowledge base of the running plan with a
  time to live (2 s, as PNP).

The sources are *non-blocking* (they answer from memory) and safe to feed from ROS callback
threads; the knowledge base asks them once per step.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Callable, Iterable
from typing import Any

from pnpy.ros.config import EventsConfig, TopicCondition
from pnpy.ros.expr import ExprError, FieldTest, parse_test

__all__ = ["EventTopic", "FeedbackBoard", "TopicConditions"]

log = logging.getLogger("pnpy.ros.conditions")

Now = Callable[[], float]


class TopicConditions:
    """Atoms from topic messages, with staleness (a condition source)."""

    nonblocking = True

    def __init__(self, conditions: Iterable[TopicCondition], now: Now) -> None:
        self.conditions = {c.atom: c for c in conditions}
        self._now = now
        self._lock = threading.Lock()
        self._values: dict[str, tuple[bool | None, float]] = {}
        self._subscriptions: list[Any] = []

    def attach(self, node: Any, callback_group: Any = None) -> None:
        """Subscribe to every topic the conditions read (one subscription per topic and type)."""
        from pnpy.ros.qos import qos_profile

        by_topic: dict[tuple[str, str], list[TopicCondition]] = {}
        for c in self.conditions.values():
            by_topic.setdefault((c.topic, c.type_name), []).append(c)
        for (topic, _), group in by_topic.items():
            qos = qos_profile(group[0].qos)
            sub = node.create_subscription(
                group[0].msg_cls,
                topic,
                lambda msg, g=tuple(group): self.receive(g, msg),
                qos,
                callback_group=callback_group,
            )
            self._subscriptions.append(sub)

    def receive(self, conditions: Iterable[TopicCondition], msg: Any) -> None:
        """A message arrived for ``conditions``: evaluate each test now."""
        now = self._now()
        with self._lock:
            for c in conditions:
                self._values[c.atom] = (c.test.evaluate(msg), now)

    def value(self, atom: str) -> bool | None:
        c = self.conditions.get(atom)
        if c is None:
            return None
        with self._lock:
            entry = self._values.get(atom)
        if entry is None:
            return None
        value, stamp = entry
        if c.stale is not None and self._now() - stamp > c.stale:
            return None
        return value


_FEEDBACK = re.compile(r"^(?P<exe>[^.]+)\.feedback\.(?P<test>.+)$")


class FeedbackBoard:
    """The latest goal feedback of each running ROS action, readable by guards (a condition source)."""

    nonblocking = True

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._latest: dict[str, tuple[str, Any]] = {}
        self._tests: dict[str, tuple[str, FieldTest] | None] = {}

    def update(self, name: str, action: str, feedback: Any) -> None:
        """Executable ``name`` (action part ``action``) got ``feedback``."""
        with self._lock:
            self._latest[name] = (action, feedback)

    def clear(self, name: str) -> None:
        """``name`` stopped: its feedback is unknown again."""
        with self._lock:
            self._latest.pop(name, None)

    def latest(self, name: str) -> Any:
        """The latest feedback of ``name`` (full name, else action part), or None."""
        with self._lock:
            entry = self._latest.get(name)
            if entry is not None:
                return entry[1]
            for action, fb in self._latest.values():
                if action == name:
                    return fb
        return None

    def value(self, atom: str) -> bool | None:
        parsed = self._tests.get(atom, ...)
        if parsed is ...:
            parsed = self._parse(atom)
            self._tests[atom] = parsed
        if parsed is None:
            return None
        name, test = parsed
        fb = self.latest(name)
        if fb is None:
            return None
        return test.evaluate(fb)

    @staticmethod
    def _parse(atom: str) -> tuple[str, FieldTest] | None:
        m = _FEEDBACK.match(atom)
        if not m:
            return None
        try:
            return m.group("exe"), parse_test(m.group("test"))
        except ExprError:
            log.warning("guard atom %r looks like a feedback test but does not parse: unknown", atom)
            return None


class EventTopic:
    """Posts each ``std_msgs/String`` message as an event to the running plan's knowledge base."""

    def __init__(self, config: EventsConfig, kb_of: Callable[[], Any]) -> None:
        self.config = config
        self._kb_of = kb_of
        self._subscription: Any = None
        self.received = 0

    def attach(self, node: Any, callback_group: Any = None) -> None:
        if not self.config.topic:
            return
        from std_msgs.msg import String

        from pnpy.ros.qos import qos_profile

        self._subscription = node.create_subscription(
            String, self.config.topic, self.receive, qos_profile(self.config.qos), callback_group=callback_group
        )

    def receive(self, msg: Any) -> None:
        name = str(msg.data).strip()
        if not name:
            return
        self.received += 1
        kb = self._kb_of()
        if kb is None:
            log.info("event %r arrived while no plan runs: dropped", name)
            return
        kb.post(name, ttl=self.config.ttl)
