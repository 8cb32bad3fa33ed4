"""The ``ros:`` section of a bindings file, parsed and checked against the interface types.

Every type named here is imported and every field path is resolved when the file is read, so
an unknown type, a misspelt field or a literal that does not fit its field is a `BindingError`
at the ``file:line:col`` it was written, before the node starts. See docs/ros.md for the
syntax; in short::

    ros:
      server_timeout: 5                    # default wait for a server to appear (s)
      stale: 2.0                           # default age after which a topic condition is unknown
      actions:
        goto_*:                            # an executable name or glob, as under actions:
          type: nav2_msgs/action/NavigateToPose     # action, service (srv) or topic (msg)
          name: navigate_to_pose
          positional: [target]             # goto_A -> target = "A"
          goal:                            # request: for a service, message: for a topic
            pose.header.frame_id: map
            pose.pose.position.x: $target.x        # a column of the target's table row
          tables:
            target: {A: {x: 1.0}, B: {x: 3.5}}
          timeout: 120                     # the whole action (waiting for the server included)
          result_timeout: 90               # from the goal's sending to its result
      conditions:
        personHere: /person_detected       # a std_msgs/Bool topic
        batteryLow: {expr: "/battery.percentage < 0.2", type: sensor_msgs/msg/BatteryState, stale: 5}
      events: pnp/conditionEvent           # std_msgs/String event names (PNP's topic)
      engagement: /engagement_detector/value      # std_msgs/Float32 in [0, 1]
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field
from typing import Any, Mapping

from pnpy.runtime.actions.bindings import BindingError
from pnpy.runtime.actions.located_yaml import Node
from pnpy.runtime.actions.params import REQUIRED
from pnpy.core.diagnostics import Location
from pnpy.ros.expr import ExprError, FieldTest, parse_test, parse_topic_test
from pnpy.ros.interfaces import (
    FieldInfo,
    InterfaceError,
    convert,
    fields_of,
    import_interface,
    interface_parts,
    resolve_field,
)

__all__ = [
    "DEFAULT_ENGAGEMENT_TOPIC",
    "DEFAULT_EVENTS_TOPIC",
    "EngagementConfig",
    "EventsConfig",
    "FieldValue",
    "RosActionBinding",
    "RosConfig",
    "TopicCondition",
    "parse_ros_section",
]

DEFAULT_EVENTS_TOPIC = "pnp/conditionEvent"
"""PNP's event topic (pnp_ros names.h), relative to the node's namespace."""
DEFAULT_EVENT_TTL = 2.0
"""PNP's TIME_THRESHOLD: an event older than 2 s no longer counts."""
DEFAULT_ENGAGEMENT_TOPIC = "/engagement_detector/value"
"""Where the LCAS engagement detector publishes its std_msgs/Float32."""
DEFAULT_SERVER_TIMEOUT = 5.0
QOS_NAMES = ("default", "sensor", "latched")

_SECTION_KEYS = {"actions", "conditions", "events", "engagement", "server_timeout", "stale"}
_ACTION_KEYS = {
    "type",
    "name",
    "goal",
    "request",
    "message",
    "positional",
    "params",
    "tables",
    "timeout",
    "server_timeout",
    "result_timeout",
    "result",
    "success",
    "hold",
    "qos",
}
_FIELDS_KEY = {"action": "goal", "srv": "request", "msg": "message"}
_CONDITION_KEYS = {"expr", "type", "stale", "qos"}
_EVENTS_KEYS = {"topic", "ttl", "qos"}
_ENGAGEMENT_KEYS = {"topic", "type", "field", "model", "rate", "device", "qos", "stale"}
_ROS_NAME = re.compile(r"^~?/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*$")
_REF = re.compile(r"^\$([A-Za-z_][A-Za-z0-9_]*)(?:\.([A-Za-z_][A-Za-z0-9_]*))?$")
_TEMPLATE_REF = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?:\.([A-Za-z_][A-Za-z0-9_]*))?\}")
_PARAM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_ATOM = re.compile(r'^[A-Za-z][-@A-Za-z0-9._#{,}<>"+^/_]*$')
_TYPE_WORDS = {"int": int, "float": float, "str": str, "bool": bool, "any": Any}
_IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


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
            return _TEMPLATE_REF.sub(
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
                raise InterfaceError(f"{self.pattern} {_FIELDS_KEY[self.kind]} field {fv.path}: {exc}") from None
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


# -- parsing ------------------------------------------------------------------------------------


def parse_ros_section(node: Node | None, source: str = "<bindings>") -> RosConfig:
    """Parse and check a ``ros:`` node (None: the defaults)."""
    cfg = RosConfig()
    if node is None or node.value is None:
        cfg.engagement = _engagement(None, cfg)
        return cfg
    if not node.is_mapping:
        raise BindingError("ros: must be a mapping (actions, conditions, events, engagement)", node.loc)
    top: dict[str, Node] = node.value
    _no_unknown(top, _SECTION_KEYS, "ros:")
    if "server_timeout" in top:
        cfg.server_timeout = _seconds(top["server_timeout"], "server_timeout")
    if "stale" in top:
        cfg.stale = _seconds(top["stale"], "stale", allow_none=True)
    actions = top.get("actions")
    if actions is not None and actions.value is not None:
        if not actions.is_mapping:
            raise BindingError("ros.actions must map action names or globs to ROS bindings", actions.loc)
        for pattern, entry in actions.value.items():
            cfg.actions.append(_action(pattern, entry, cfg))
    conditions = top.get("conditions")
    if conditions is not None and conditions.value is not None:
        if not conditions.is_mapping:
            raise BindingError("ros.conditions must map guard atoms to topic tests", conditions.loc)
        for atom, entry in conditions.value.items():
            cfg.conditions.append(_condition(atom, entry, cfg))
    if "events" in top:
        cfg.events = _events(top["events"])
    cfg.engagement = _engagement(top.get("engagement", _ABSENT), cfg)
    return cfg


_ABSENT: Any = object()


def _no_unknown(fields: dict[str, Node], allowed: set[str], what: str) -> None:
    for key, n in fields.items():
        if key not in allowed:
            raise BindingError(
                f"unknown key {key!r} in {what} (allowed: {', '.join(sorted(allowed))})", n.key_loc or n.loc
            )


def _seconds(n: Node, what: str, allow_none: bool = False) -> Any:
    v = n.value
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or (isinstance(v, float) and math.isnan(v)):
        raise BindingError(f"{what} must be a number of seconds (>= 0), got {v!r}", n.loc)
    return None if math.isinf(v) else float(v)


def _ros_name(n: Node, what: str) -> str:
    v = n.value
    if not isinstance(v, str) or not _ROS_NAME.match(v.strip()):
        raise BindingError(f"{what} must be a ROS name such as /navigate_to_pose, got {v!r}", n.loc)
    return v.strip()


def _qos(n: Node | None, default: str) -> str:
    if n is None:
        return default
    if n.value not in QOS_NAMES:
        raise BindingError(f"qos must be one of {', '.join(QOS_NAMES)}, got {n.value!r}", n.loc)
    return str(n.value)


def _interface(n: Node, expect: str | None = None) -> tuple[str, type, str]:
    if not isinstance(n.value, str):
        raise BindingError(f"type must be an interface type name such as std_msgs/msg/Bool, got {n.value!r}", n.loc)
    try:
        kind, cls = import_interface(n.value, expect)
    except InterfaceError as exc:
        raise BindingError(str(exc), n.loc) from None
    return kind, cls, n.value.strip().replace(".", "/")


def _action(pattern: str, n: Node, cfg: RosConfig) -> RosActionBinding:
    key_loc = n.key_loc or n.loc
    if not pattern.strip():
        raise BindingError("empty action name", key_loc)
    if not n.is_mapping:
        raise BindingError(f"ROS binding of {pattern!r} must be a mapping with type: and name:", n.loc)
    f: dict[str, Node] = n.value
    _no_unknown(f, _ACTION_KEYS, f"ROS binding of {pattern!r}")
    if "type" not in f:
        raise BindingError(
            f"ROS binding of {pattern!r} needs type: (pkg/action/Name, pkg/srv/Name or pkg/msg/Name)", key_loc
        )
    kind, iface, type_name = _interface(f["type"])
    if "name" not in f:
        what = {"action": "the action server's name", "srv": "the service's name", "msg": "the topic"}[kind]
        raise BindingError(f"ROS binding of {pattern!r} needs name: ({what})", key_loc)
    name = _ros_name(f["name"], "name")
    parts = interface_parts(kind, iface)
    fields_key = _FIELDS_KEY[kind]
    for other in _FIELDS_KEY.values():
        if other != fields_key and other in f:
            article = "an" if kind == "action" else "a"
            raise BindingError(
                f"{type_name} is {article} {_kind_word(kind)} type: its fields go under {fields_key}:, not {other}:",
                f[other].key_loc or f[other].loc,
            )
    msg_cls = parts[fields_key]
    label = f"{type_name} {fields_key}"
    tables = _tables(f.get("tables"))
    fields: list[FieldValue] = []
    refs: dict[str, Location] = {}
    if fields_key in f and f[fields_key].value is not None:
        fnode = f[fields_key]
        if not fnode.is_mapping:
            raise BindingError(f"{fields_key}: must map field paths to values", fnode.loc)
        for path, vnode in fnode.value.items():
            _field_values(msg_cls, label, path, vnode, tables, fields, refs)
    declared = _params(f.get("params"))
    params: dict[str, Any] = {name: REQUIRED for name in refs}
    params.update(declared)
    for table in tables:
        params.setdefault(table, REQUIRED)
    positional: tuple[str, ...] = ()
    if "positional" in f:
        pnode = f["positional"]
        items = pnode.value if isinstance(pnode.value, list) else None
        if items is None or not all(isinstance(i.value, str) for i in items):
            raise BindingError("positional must be a list of parameter names", pnode.loc)
        for item in items:
            if item.value not in params:
                raise BindingError(
                    f"positional parameter {item.value!r} is used by no field and not declared under params:", item.loc
                )
        positional = tuple(i.value for i in items)
    binding = RosActionBinding(
        pattern=pattern,
        kind=kind,
        type_name=type_name,
        interface=iface,
        name=name,
        msg_cls=msg_cls,
        fields=fields,
        params=params,
        positional=positional,
        tables={k: v for k, (v, _) in tables.items()},
        location=key_loc,
        server_timeout=cfg.server_timeout,
        qos=_qos(f.get("qos"), "default"),
    )
    if "timeout" in f:
        t = f["timeout"].value
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not t > 0:
            raise BindingError(
                f"timeout must be a positive number of seconds (.inf for none), got {t!r}", f["timeout"].loc
            )
        binding.timeout = float(t)
    if "server_timeout" in f:
        binding.server_timeout = _seconds(f["server_timeout"], "server_timeout")
    if "result_timeout" in f:
        if kind == "msg":
            raise BindingError(
                "a topic has no result: result_timeout: is for actions and services",
                f["result_timeout"].key_loc or f["result_timeout"].loc,
            )
        binding.result_timeout = _seconds(f["result_timeout"], "result_timeout", allow_none=True)
    if "result" in f:
        if kind == "msg":
            raise BindingError(
                "a topic has no result: result: is for actions and services", f["result"].key_loc or f["result"].loc
            )
        result_cls = parts["result" if kind == "action" else "response"]
        binding.result = _result_tests(
            f["result"], result_cls, f"{type_name} {'result' if kind == 'action' else 'response'}"
        )
    binding.success = _success(f.get("success"), kind, parts, type_name)
    if "hold" in f:
        if kind != "msg":
            raise BindingError("hold: is for topic bindings only", f["hold"].key_loc or f["hold"].loc)
        binding.hold = _seconds(f["hold"], "hold")
    return binding


def _kind_word(kind: str) -> str:
    return {"action": "action", "srv": "service", "msg": "message"}[kind]


def _tables(n: Node | None) -> dict[str, tuple[dict[str, dict[str, Any]], Node]]:
    out: dict[str, tuple[dict[str, dict[str, Any]], Node]] = {}
    if n is None or n.value is None:
        return out
    if not n.is_mapping:
        raise BindingError("tables: must map parameter names to tables (row -> column -> value)", n.loc)
    for pname, tnode in n.value.items():
        if not _PARAM_NAME.match(pname):
            raise BindingError(f"table name {pname!r} must be a parameter name", tnode.key_loc or tnode.loc)
        if not tnode.is_mapping or not tnode.value:
            raise BindingError(f"table {pname!r} must map row names to columns ({{A: {{x: 1.0}}}})", tnode.loc)
        rows: dict[str, dict[str, Any]] = {}
        for row, rnode in tnode.value.items():
            if not rnode.is_mapping:
                raise BindingError(f"row {row!r} of table {pname!r} must map column names to values", rnode.loc)
            rows[row] = {c: v.plain() for c, v in rnode.value.items()}
        out[pname] = (rows, tnode)
    return out


def _field_values(
    msg_cls: type,
    label: str,
    path: str,
    vnode: Node,
    tables: dict[str, tuple[dict[str, dict[str, Any]], Node]],
    out: list[FieldValue],
    refs: dict[str, Location],
) -> None:
    where = vnode.key_loc or vnode.loc
    parts = tuple(path.split("."))
    if not all(_PARAM_NAME.match(p) for p in parts):
        raise BindingError(f"{path!r} is not a field path (names joined by dots)", where)
    try:
        info = resolve_field(msg_cls, parts, label)
    except InterfaceError as exc:
        raise BindingError(str(exc), where) from None
    value = vnode.value
    if isinstance(value, dict) and info.is_message:
        for sub, snode in value.items():
            _field_values(msg_cls, label, f"{path}.{sub}", snode, tables, out, refs)
        return
    if isinstance(value, str):
        ref = _REF.match(value.strip())
        if ref:
            pname, column = ref.group(1), ref.group(2)
            if pname == "timeout":
                raise BindingError("$timeout cannot be a field's value: timeout is the action's own limit", vnode.loc)
            _check_column(pname, column, info, tables, vnode, f"{label} field {path}")
            refs.setdefault(pname, vnode.loc)
            out.append(FieldValue(path, info, vnode.loc, param=pname, column=column))
            return
        if _TEMPLATE_REF.search(value):
            if not info.is_text:
                raise BindingError(
                    f"{label} field {path} is a {info.ros_type}: a ${{...}} text template fits only text fields"
                    " (write $name for a parameter's own value)",
                    vnode.loc,
                )
            for m in _TEMPLATE_REF.finditer(value):
                _check_column(m.group(1), m.group(2), None, tables, vnode, f"{label} field {path}")
                refs.setdefault(m.group(1), vnode.loc)
            out.append(FieldValue(path, info, vnode.loc, template=value))
            return
        if value.startswith("$$"):
            value = value[1:]
    try:
        literal = convert(vnode.plain() if not isinstance(value, str) else value, info, from_text=False)
    except InterfaceError as exc:
        raise BindingError(f"{label} field {path}: {exc}", vnode.loc) from None
    out.append(FieldValue(path, info, vnode.loc, literal=literal))


def _check_column(
    pname: str,
    column: str | None,
    info: FieldInfo | None,
    tables: dict[str, tuple[dict[str, dict[str, Any]], Node]],
    vnode: Node,
    what: str,
) -> None:
    if column is None:
        return
    if pname not in tables:
        raise BindingError(f"${pname}.{column}: there is no table {pname!r} under tables:", vnode.loc)
    rows, tnode = tables[pname]
    for row, cols in rows.items():
        if column not in cols:
            raise BindingError(
                f"row {row!r} of table {pname!r} has no column {column!r} (used by {what})", tnode.value[row].loc
            )
        if info is not None:
            try:
                convert(cols[column], info, from_text=False)
            except InterfaceError as exc:
                raise BindingError(
                    f"table {pname!r} row {row!r} column {column!r} ({what}): {exc}", tnode.value[row].value[column].loc
                ) from None


def _params(n: Node | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    if n is None or n.value is None:
        return out
    if not n.is_mapping:
        raise BindingError("params: must map parameter names to defaults", n.loc)
    for pname, pnode in n.value.items():
        if not _PARAM_NAME.match(pname) or pname == "timeout":
            raise BindingError(f"{pname!r} cannot be a parameter name", pnode.key_loc or pnode.loc)
        v = pnode.value
        if isinstance(v, str) and v in _TYPE_WORDS:
            out[pname] = REQUIRED
        elif isinstance(v, dict):
            _no_unknown(v, {"type", "default", "doc"}, f"parameter {pname!r}")
            out[pname] = v["default"].plain() if "default" in v else REQUIRED
        else:
            out[pname] = pnode.plain()
    return out


def _result_tests(n: Node, result_cls: type, label: str) -> list[tuple[str, FieldTest]]:
    if not n.is_mapping:
        raise BindingError("result: must map fluent names to tests on the result (field OP value)", n.loc)
    out: list[tuple[str, FieldTest]] = []
    for fluent, tnode in n.value.items():
        if not _ATOM.match(fluent):
            raise BindingError(f"{fluent!r} is not a guard atom name", tnode.key_loc or tnode.loc)
        out.append((fluent, _test(tnode, result_cls, label)))
    return out


def _test(tnode: Node, msg_cls: type, label: str) -> FieldTest:
    if not isinstance(tnode.value, str):
        raise BindingError(f'expected a test such as "field < 0.2", got {tnode.value!r}', tnode.loc)
    try:
        test = parse_test(tnode.value)
    except ExprError as exc:
        raise BindingError(str(exc), tnode.loc) from None
    check_test(test, msg_cls, label, tnode.loc)
    return test


def check_test(test: FieldTest, msg_cls: type, label: str, loc: Location) -> None:
    """The test's field exists in ``msg_cls`` and its literal can be compared with it."""
    try:
        info = resolve_field(msg_cls, test.path, label)
    except InterfaceError as exc:
        raise BindingError(str(exc), loc) from None
    if test.op is None:
        if not info.is_bool:
            raise BindingError(
                f"{label} field {test.path_text} is a {info.ros_type}, not a boolean: compare it (field < value)", loc
            )
        return
    lit = test.literal
    ok = (
        (isinstance(lit, bool) and info.is_bool)
        or (isinstance(lit, (int, float)) and not isinstance(lit, bool) and info.is_number)
        or (isinstance(lit, str) and info.is_text)
    )
    if not ok:
        raise BindingError(
            f"{label} field {test.path_text} is a {info.ros_type}: it cannot be compared with {lit!r}", loc
        )


def _success(n: Node | None, kind: str, parts: dict[str, type], type_name: str) -> tuple[str | int, ...] | None:
    if kind != "srv":
        if n is not None:
            raise BindingError("success: is for service bindings only", n.key_loc or n.loc)
        return None
    response = parts["response"]
    if n is None:
        return ("success",) if fields_of(response).get("success") == "boolean" else None
    if n.value is None:
        return None
    if not isinstance(n.value, str):
        raise BindingError("success: names a boolean field of the response (or null)", n.loc)
    path = tuple(n.value.split("."))
    try:
        info = resolve_field(response, path, f"{type_name} response")
    except InterfaceError as exc:
        raise BindingError(str(exc), n.loc) from None
    if not info.is_bool:
        raise BindingError(f"success: {n.value} is a {info.ros_type}, not a boolean", n.loc)
    return path


def _condition(atom: str, n: Node, cfg: RosConfig) -> TopicCondition:
    key_loc = n.key_loc or n.loc
    if not _ATOM.match(atom) or ("." in atom and atom.rsplit(".", 1)[1] in ("finished", "failed", "running")):
        raise BindingError(f"{atom!r} is not an external guard atom name", key_loc)
    fields: dict[str, Node]
    if isinstance(n.value, str):
        fields = {"expr": n}
    elif n.is_mapping:
        fields = n.value
        _no_unknown(fields, _CONDITION_KEYS, f"condition {atom!r}")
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
        _, msg_cls, type_name = _interface(fields["type"], "msg")
    else:
        type_name = "std_msgs/msg/Bool"
        msg_cls = import_interface(type_name)[1]
    check_test(test, msg_cls, f"{type_name} on {topic}", enode.loc)
    stale = _seconds(fields["stale"], "stale", allow_none=True) if "stale" in fields else cfg.stale
    return TopicCondition(atom, topic, type_name, msg_cls, test, key_loc, stale, _qos(fields.get("qos"), "sensor"))


def _events(n: Node) -> EventsConfig:
    if n.value is None:
        return EventsConfig(topic=None)
    if isinstance(n.value, str):
        return EventsConfig(topic=_ros_name(n, "events"))
    if not n.is_mapping:
        raise BindingError("events: is a topic name, a mapping (topic, ttl, qos) or null", n.loc)
    f: dict[str, Node] = n.value
    _no_unknown(f, _EVENTS_KEYS, "events")
    out = EventsConfig()
    if "topic" in f:
        out.topic = None if f["topic"].value is None else _ros_name(f["topic"], "events topic")
    if "ttl" in f:
        out.ttl = _seconds(f["ttl"], "ttl", allow_none=True)
    out.qos = _qos(f.get("qos"), "default")
    return out


def _engagement(n: Any, cfg: RosConfig) -> EngagementConfig:
    out = EngagementConfig()
    if n is None or n is _ABSENT:
        out.msg_cls = import_interface(out.type_name)[1]
        return out
    if n.value is None:
        return EngagementConfig(topic=None)
    f: dict[str, Node]
    if isinstance(n.value, str):
        f = {"topic": n}
    elif n.is_mapping:
        f = n.value
        _no_unknown(f, _ENGAGEMENT_KEYS, "engagement")
    else:
        raise BindingError("engagement: is a topic name, a mapping (topic, type, field, model, rate) or null", n.loc)
    out.location = n.loc
    if "topic" in f:
        out.topic = _ros_name(f["topic"], "engagement topic")
    if "type" in f:
        _, cls, out.type_name = _interface(f["type"], "msg")
        out.msg_cls = cls
    else:
        out.msg_cls = import_interface(out.type_name)[1]
    out.image = out.type_name in _IMAGE_TYPES
    out.compressed = out.type_name == "sensor_msgs/msg/CompressedImage"
    if out.image:
        out.qos = "sensor"
        if "field" in f:
            raise BindingError(
                "field: is for number topics; an image goes through pnpy's engagement estimator",
                f["field"].key_loc or f["field"].loc,
            )
    else:
        if "field" in f:
            if not isinstance(f["field"].value, str):
                raise BindingError("field: names a numeric field of the message", f["field"].loc)
            try:
                test = parse_test(f["field"].value)
            except ExprError as exc:
                raise BindingError(str(exc), f["field"].loc) from None
            out.path = test.path
        try:
            info = resolve_field(out.msg_cls, out.path, out.type_name)  # type: ignore[arg-type]
        except InterfaceError as exc:
            raise BindingError(f"engagement: {exc}", (f.get("field") or f.get("type") or n).loc) from None
        if not info.is_number:
            raise BindingError(
                f"engagement field {'.'.join(map(str, out.path))} of {out.type_name} is a {info.ros_type}, not a number",
                n.loc,
            )
        for key in ("model", "device"):
            if key in f:
                raise BindingError(f"{key}: is for image topics (sensor_msgs/msg/Image)", f[key].key_loc or f[key].loc)
    if "model" in f:
        if not isinstance(f["model"].value, str):
            raise BindingError("model: is the path of a trained engagement model (MODEL.pt)", f["model"].loc)
        out.model = f["model"].value
    if "device" in f:
        out.device = str(f["device"].value)
    if "rate" in f:
        r = f["rate"].value
        if isinstance(r, bool) or not isinstance(r, (int, float)) or not r > 0:
            raise BindingError(f"rate must be a positive number of samples per second, got {r!r}", f["rate"].loc)
        out.rate = float(r)
    if "stale" in f:
        out.stale = _seconds(f["stale"], "stale") or 1.0
    out.qos = _qos(f.get("qos"), out.qos)
    return out
