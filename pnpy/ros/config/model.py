"""What a parsed ``ros:`` section is: its defaults and the bindings, conditions, events and
engagement settings the node builds its ROS parts from."""

from __future__ import annotations

import copy
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pnpy.core.diagnostics import Location
from pnpy.ros.expr import FieldTest
from pnpy.ros.interfaces import FieldInfo, InterfaceError, convert

DEFAULT_EVENTS_TOPIC = "pnp/conditionEvent"
"""PNP's event topic (pnp_ros names.h), relative to the node's namespace."""
DEFAULT_EVENT_TTL = 2.0
"""PNP's TIME_THRESHOLD: an event older than 2 s no longer counts."""
DEFAULT_ENGAGEMENT_TOPIC = "/engagement_detector/value"
"""Where the LCAS engagement detector publishes its std_msgs/Float32."""
DEFAULT_SERVER_TIMEOUT = 5.0

FIELDS_KEY = {"action": "goal", "srv": "request", "msg": "message"}
TEMPLATE_REF = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?:\.([A-Za-z_][A-Za-z0-9_]*))?\}")


@dataclass
class FieldValue:
    """One field of a goal, request or message: a literal, a parameter, or a text template."""

    path: str
    info: FieldInfo
    location: Location
    literal: Any = None
    param: str | None = None
    column: str | None = None
    """With ``param``: read this column of the parameter's table row (``$target.x``)."""
    template: str | None = None

    def value(self, args: Mapping[str, Any], tables: Mapping[str, Mapping[str, Mapping[str, Any]]]) -> Any:
        """The field's value for one action instance's parameters."""
        if self.template is not None:
            return TEMPLATE_REF.sub(
                lambda m: _text(_lookup(m.group(1), m.group(2), args, tables)), self.template
            ).replace("$$", "$")
        if self.param is not None:
            return _lookup(self.param, self.column, args, tables)
        return copy.deepcopy(self.literal)


def _text(value: Any) -> str:
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def _lookup(name: str, column: str | None, args: Mapping[str, Any], tables: Mapping[str, Any]) -> Any:
    if name not in args:
        raise InterfaceError(f"parameter {name!r} has no value")
    value = args[name]
    if column is None:
        return value
    rows = tables[name]
    row = rows.get(str(value))
    if row is None:
        raise InterfaceError(f"{name} = {value!r} is not a row of table {name!r} (rows: {', '.join(rows)})")
    return row[column]


@dataclass
class RosActionBinding:
    """One ``ros.actions`` entry: an action goal, a service call or a topic message."""

    pattern: str
    kind: str
    """``action``, ``srv`` or ``msg`` (a topic publish)."""
    type_name: str
    interface: type
    name: str
    msg_cls: type
    """The goal, request or message class."""
    fields: list[FieldValue]
    params: dict[str, Any]
    """Parameter name -> default (`REQUIRED` when it has none)."""
    positional: tuple[str, ...]
    tables: dict[str, dict[str, dict[str, Any]]]
    location: Location
    timeout: float | None = None
    server_timeout: float = DEFAULT_SERVER_TIMEOUT
    result_timeout: float | None = None
    """Seconds from sending the goal (request) to its result (response); None: the action's timeout only."""
    result: list[tuple[str, FieldTest]] = field(default_factory=list)
    """Fluents set from the result (action) or response (service) when it succeeds."""
    success: tuple[str | int, ...] | None = None
    """Service only: the boolean response field that says whether the call succeeded."""
    hold: float = 0.0
    """Topic only: seconds after publishing before the action finishes."""
    qos: str = "default"

    @property
    def kind_word(self) -> str:
        return {"action": "action", "srv": "service", "msg": "topic"}[self.kind]

    def build(self, args: Mapping[str, Any]) -> Any:
        """The goal, request or message for one instance (`InterfaceError` if a value does not fit)."""
        msg = self.msg_cls()
        for fv in self.fields:
            value = fv.value(args, self.tables)
            target = msg
            parts = fv.path.split(".")
            for part in parts[:-1]:
                target = getattr(target, part)
            try:
                setattr(target, parts[-1], convert(value, fv.info, from_text=True))
            except InterfaceError as exc:
                raise InterfaceError(f"{self.pattern} {FIELDS_KEY[self.kind]} field {fv.path}: {exc}") from None
        return msg


@dataclass
class TopicCondition:
    """A guard atom read from the latest message of a topic."""

    atom: str
    topic: str
    type_name: str
    msg_cls: type
    test: FieldTest
    location: Location
    stale: float | None = None
    qos: str = "sensor"


@dataclass
class EventsConfig:
    """The ``std_msgs/String`` topic whose messages are event names (None: no events topic)."""

    topic: str | None = DEFAULT_EVENTS_TOPIC
    ttl: float | None = DEFAULT_EVENT_TTL
    qos: str = "default"


@dataclass
class EngagementConfig:
    """Where engagement comes from: a number topic, or camera images through pnpy's estimator."""

    topic: str | None = DEFAULT_ENGAGEMENT_TOPIC
    type_name: str = "std_msgs/msg/Float32"
    msg_cls: type | None = None
    path: tuple[str | int, ...] = ("data",)
    image: bool = False
    compressed: bool = False
    model: str | None = None
    rate: float = 1.0
    device: str = "cpu"
    stale: float = 1.0
    qos: str = "sensor"
    location: Location | None = None


@dataclass
class RosConfig:
    """The whole ``ros:`` section."""

    actions: list[RosActionBinding] = field(default_factory=list)
    conditions: list[TopicCondition] = field(default_factory=list)
    events: EventsConfig = field(default_factory=EventsConfig)
    engagement: EngagementConfig = field(default_factory=EngagementConfig)
    server_timeout: float = DEFAULT_SERVER_TIMEOUT
    stale: float | None = None
