"""``ros.actions``: an executable name or glob bound to an action goal, a service call or a
topic message. `parse_action` reads one entry in the order its parts depend on each other:
the entry itself, its interface type and ROS name, the goal (request, message) fields, the
parameters and positional names they use, then the time limits and what the result says."""

from __future__ import annotations

from typing import Any

from pnpy.core.diagnostics import Location
from pnpy.core.located_yaml import Node
from pnpy.ros.config.fields import declared_params, field_values, tables_of
from pnpy.ros.config.model import FIELDS_KEY, FieldValue, RosActionBinding, RosConfig
from pnpy.ros.config.results import result_tests, success_field
from pnpy.ros.config.values import interface_type, qos_name, ros_name, seconds
from pnpy.ros.interfaces import interface_parts
from pnpy.runtime.actions.bindings import BindingError, no_unknown
from pnpy.runtime.actions.params import REQUIRED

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

Tables = dict[str, tuple[dict[str, dict[str, Any]], Node]]


def parse_action(pattern: str, n: Node, cfg: RosConfig) -> RosActionBinding:
    """One ``ros.actions`` entry, checked against its interface type."""
    f, key_loc = _entry(pattern, n)
    kind, iface, type_name, name = _target(pattern, f, key_loc)
    parts = interface_parts(kind, iface)
    fields_key = _fields_key(kind, type_name, f)
    msg_cls = parts[fields_key]
    tables = tables_of(f.get("tables"))
    fields, refs = _message_fields(f, fields_key, msg_cls, f"{type_name} {fields_key}", tables)
    params = _parameters(f.get("params"), refs, tables)
    binding = RosActionBinding(
        pattern=pattern,
        kind=kind,
        type_name=type_name,
        interface=iface,
        name=name,
        msg_cls=msg_cls,
        fields=fields,
        params=params,
        positional=_positional(f, params),
        tables={k: v for k, (v, _) in tables.items()},
        location=key_loc,
        server_timeout=cfg.server_timeout,
        qos=qos_name(f.get("qos"), "default"),
    )
    _time_limits(binding, f, kind)
    _result(binding, f, kind, parts, type_name)
    return binding


def _entry(pattern: str, n: Node) -> tuple[dict[str, Node], Location]:
    """The entry's keys (a mapping of known keys) and where its name is written."""
    key_loc = n.key_loc or n.loc
    if not pattern.strip():
        raise BindingError("empty action name", key_loc)
    if not n.is_mapping:
        raise BindingError(f"ROS binding of {pattern!r} must be a mapping with type: and name:", n.loc)
    f: dict[str, Node] = n.value
    no_unknown(f, _ACTION_KEYS, f"ROS binding of {pattern!r}")
    return f, key_loc


def _target(pattern: str, f: dict[str, Node], key_loc: Location) -> tuple[str, type, str, str]:
    """(kind, interface, type name, ROS name) from ``type:`` and ``name:``, both required."""
    if "type" not in f:
        raise BindingError(
            f"ROS binding of {pattern!r} needs type: (pkg/action/Name, pkg/srv/Name or pkg/msg/Name)", key_loc
        )
    kind, iface, type_name = interface_type(f["type"])
    if "name" not in f:
        what = {"action": "the action server's name", "srv": "the service's name", "msg": "the topic"}[kind]
        raise BindingError(f"ROS binding of {pattern!r} needs name: ({what})", key_loc)
    return kind, iface, type_name, ros_name(f["name"], "name")


def _fields_key(kind: str, type_name: str, f: dict[str, Node]) -> str:
    """``goal``, ``request`` or ``message``: the key this kind's fields go under (another one is an error)."""
    fields_key = FIELDS_KEY[kind]
    for other in FIELDS_KEY.values():
        if other != fields_key and other in f:
            article = "an" if kind == "action" else "a"
            raise BindingError(
                f"{type_name} is {article} {_kind_word(kind)} type: its fields go under {fields_key}:, not {other}:",
                f[other].key_loc or f[other].loc,
            )
    return fields_key


def _message_fields(
    f: dict[str, Node], fields_key: str, msg_cls: type, label: str, tables: Tables
) -> tuple[list[FieldValue], dict[str, Location]]:
    """The goal (request, message) fields, and the parameters they refer to (first use each)."""
    fields: list[FieldValue] = []
    refs: dict[str, Location] = {}
    if fields_key in f and f[fields_key].value is not None:
        fnode = f[fields_key]
        if not fnode.is_mapping:
            raise BindingError(f"{fields_key}: must map field paths to values", fnode.loc)
        for path, vnode in fnode.value.items():
            field_values(msg_cls, label, path, vnode, tables, fields, refs)
    return fields, refs


def _parameters(n: Node | None, refs: dict[str, Location], tables: Tables) -> dict[str, Any]:
    """Parameter name -> default: those the fields use, those declared, one per table."""
    declared = declared_params(n)
    params: dict[str, Any] = {name: REQUIRED for name in refs}
    params.update(declared)
    for table in tables:
        params.setdefault(table, REQUIRED)
    return params


def _positional(f: dict[str, Node], params: dict[str, Any]) -> tuple[str, ...]:
    """``positional:``, the parameters an executable's name gives in order (goto_A -> target)."""
    if "positional" not in f:
        return ()
    pnode = f["positional"]
    items = pnode.value if isinstance(pnode.value, list) else None
    if items is None or not all(isinstance(i.value, str) for i in items):
        raise BindingError("positional must be a list of parameter names", pnode.loc)
    for item in items:
        if item.value not in params:
            raise BindingError(
                f"positional parameter {item.value!r} is used by no field and not declared under params:", item.loc
            )
    return tuple(i.value for i in items)


def _time_limits(binding: RosActionBinding, f: dict[str, Node], kind: str) -> None:
    """``timeout``, ``server_timeout`` and ``result_timeout`` (not for topics)."""
    if "timeout" in f:
        t = f["timeout"].value
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not t > 0:
            raise BindingError(
                f"timeout must be a positive number of seconds (.inf for none), got {t!r}", f["timeout"].loc
            )
        binding.timeout = float(t)
    if "server_timeout" in f:
        binding.server_timeout = seconds(f["server_timeout"], "server_timeout")
    if "result_timeout" in f:
        if kind == "msg":
            raise BindingError(
                "a topic has no result: result_timeout: is for actions and services",
                f["result_timeout"].key_loc or f["result_timeout"].loc,
            )
        binding.result_timeout = seconds(f["result_timeout"], "result_timeout", allow_none=True)


def _result(binding: RosActionBinding, f: dict[str, Node], kind: str, parts: dict[str, type], type_name: str) -> None:
    """``result`` (fluents from the result or response), ``success`` (services) and ``hold`` (topics)."""
    if "result" in f:
        if kind == "msg":
            raise BindingError(
                "a topic has no result: result: is for actions and services", f["result"].key_loc or f["result"].loc
            )
        result_cls = parts["result" if kind == "action" else "response"]
        binding.result = result_tests(
            f["result"], result_cls, f"{type_name} {'result' if kind == 'action' else 'response'}"
        )
    binding.success = success_field(f.get("success"), kind, parts, type_name)
    if "hold" in f:
        if kind != "msg":
            raise BindingError("hold: is for topic bindings only", f["hold"].key_loc or f["hold"].loc)
        binding.hold = seconds(f["hold"], "hold")


def _kind_word(kind: str) -> str:
    return {"action": "action", "srv": "service", "msg": "message"}[kind]
