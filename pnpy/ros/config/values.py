"""Checks of the single values a ``ros:`` section holds: known keys, seconds, ROS names, QoS
profile names, interface types, parameter and guard-atom names. Each wrong value is a
`BindingError` at its own ``file:line:col``."""

from __future__ import annotations

import math
import re
from typing import Any

from pnpy.core.guards import ATOM_PATTERN
from pnpy.core.located_yaml import Node
from pnpy.ros.interfaces import InterfaceError, import_interface
from pnpy.runtime.actions.bindings import BindingError

QOS_NAMES = ("default", "sensor", "latched")
_ROS_NAME = re.compile(r"^~?/?[A-Za-z_][A-Za-z0-9_]*(?:/[A-Za-z_][A-Za-z0-9_]*)*$")
PARAM_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
ATOM = re.compile(rf"^{ATOM_PATTERN}$")
"""A guard atom's name (the alphabet of `pnpy.core.guards`)."""
ABSENT: Any = object()
"""A key that is not there at all (unlike one set to null)."""


def seconds(n: Node, what: str, allow_none: bool = False) -> Any:
    v = n.value
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not v >= 0 or (isinstance(v, float) and math.isnan(v)):
        raise BindingError(f"{what} must be a number of seconds (>= 0), got {v!r}", n.loc)
    return None if math.isinf(v) else float(v)


def ros_name(n: Node, what: str) -> str:
    v = n.value
    if not isinstance(v, str) or not _ROS_NAME.match(v.strip()):
        raise BindingError(f"{what} must be a ROS name such as /navigate_to_pose, got {v!r}", n.loc)
    return v.strip()


def qos_name(n: Node | None, default: str) -> str:
    if n is None:
        return default
    if n.value not in QOS_NAMES:
        raise BindingError(f"qos must be one of {', '.join(QOS_NAMES)}, got {n.value!r}", n.loc)
    return str(n.value)


def interface_type(n: Node, expect: str | None = None) -> tuple[str, type, str]:
    if not isinstance(n.value, str):
        raise BindingError(f"type must be an interface type name such as std_msgs/msg/Bool, got {n.value!r}", n.loc)
    try:
        kind, cls = import_interface(n.value, expect)
    except InterfaceError as exc:
        raise BindingError(str(exc), n.loc) from None
    return kind, cls, n.value.strip().replace(".", "/")
