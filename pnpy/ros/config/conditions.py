"""``ros.conditions`` (guard atoms read from the latest message of a topic) and ``ros.events``
(the topic whose messages are event names)."""

from __future__ import annotations

from pnpy.core.located_yaml import Node
from pnpy.ros.config.model import EventsConfig, RosConfig, TopicCondition
from pnpy.ros.config.results import check_test
from pnpy.ros.config.values import ATOM, interface_type, qos_name, ros_name, seconds
from pnpy.ros.expr import ExprError, parse_topic_test
from pnpy.ros.interfaces import import_interface
from pnpy.runtime.actions.bindings import BindingError, no_unknown

_CONDITION_KEYS = {"expr", "type", "stale", "qos"}
_EVENTS_KEYS = {"topic", "ttl", "qos"}


def parse_condition(atom: str, n: Node, cfg: RosConfig) -> TopicCondition:
    key_loc = n.key_loc or n.loc
    if not ATOM.match(atom) or ("." in atom and atom.rsplit(".", 1)[1] in ("finished", "failed", "running")):
        raise BindingError(f"{atom!r} is not an external guard atom name", key_loc)
    fields: dict[str, Node]
    if isinstance(n.value, str):
        fields = {"expr": n}
    elif n.is_mapping:
        fields = n.value
        no_unknown(fields, _CONDITION_KEYS, f"condition {atom!r}")
    else:
        raise BindingError(
            f'condition {atom!r} must be a topic test ("/door", "/battery.percentage < 0.2") or a mapping with expr:',
            n.loc,
        )
    if "expr" not in fields:
        raise BindingError(f"condition {atom!r} needs expr: (the topic and the test)", key_loc)
    enode = fields["expr"]
    if not isinstance(enode.value, str):
        raise BindingError(f'expected a topic test such as "/battery.percentage < 0.2", got {enode.value!r}', enode.loc)
    try:
        topic, test = parse_topic_test(enode.value)
    except ExprError as exc:
        raise BindingError(str(exc), enode.loc) from None
    if "type" in fields:
        _, msg_cls, type_name = interface_type(fields["type"], "msg")
    else:
        type_name = "std_msgs/msg/Bool"
        msg_cls = import_interface(type_name)[1]
    check_test(test, msg_cls, f"{type_name} on {topic}", enode.loc)
    stale = seconds(fields["stale"], "stale", allow_none=True) if "stale" in fields else cfg.stale
    return TopicCondition(atom, topic, type_name, msg_cls, test, key_loc, stale, qos_name(fields.get("qos"), "sensor"))


def parse_events(n: Node) -> EventsConfig:
    if n.value is None:
        return EventsConfig(topic=None)
    if isinstance(n.value, str):
        return EventsConfig(topic=ros_name(n, "events"))
    if not n.is_mapping:
        raise BindingError("events: is a topic name, a mapping (topic, ttl, qos) or null", n.loc)
    f: dict[str, Node] = n.value
    no_unknown(f, _EVENTS_KEYS, "events")
    out = EventsConfig()
    if "topic" in f:
        out.topic = None if f["topic"].value is None else ros_name(f["topic"], "events topic")
    if "ttl" in f:
        out.ttl = seconds(f["ttl"], "ttl", allow_none=True)
    out.qos = qos_name(f.get("qos"), "default")
    return out
