"""ROS 2 interface types by name, and their fields: import, introspect, convert, set.

``import_interface("nav2_msgs/action/NavigateToPose")`` imports ``nav2_msgs.action`` with
importlib and returns the class (``pkg.action.Name`` is accepted too). Field paths
(``pose.pose.position.x``) are checked against the generated classes' own type table
(``get_fields_and_field_types``), so a misspelt field is found at start-up, and values from a
bindings file or a plan are converted to the field's type (``"10"`` for an ``int32`` from an
executable name like ``fibo_10``) with range and length checks, before any goal is sent.

Needs the interface packages (``rosidl`` generated Python), not a running ROS: importing a
message module neither initialises rclpy nor touches the network.
"""

from __future__ import annotations

import importlib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

__all__ = [
    "FieldInfo",
    "InterfaceError",
    "convert",
    "fields_of",
    "import_interface",
    "interface_parts",
    "resolve_field",
    "set_fields",
]

KINDS = ("msg", "srv", "action")
_IDENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_SEQ = re.compile(r"^sequence<(.+?)(?:,\s*(\d+))?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")
_BOUNDED_STR = re.compile(r"^(w?string)<=(\d+)$")
_INT_RANGES = {
    "int8": (-(2**7), 2**7 - 1),
    "uint8": (0, 2**8 - 1),
    "int16": (-(2**15), 2**15 - 1),
    "uint16": (0, 2**16 - 1),
    "int32": (-(2**31), 2**31 - 1),
    "uint32": (0, 2**32 - 1),
    "int64": (-(2**63), 2**63 - 1),
    "uint64": (0, 2**64 - 1),
    "octet": (0, 255),
    "byte": (0, 255),
    "char": (0, 255),
}
_FLOATS = ("float", "double", "float32", "float64", "long double")
_TRUE, _FALSE = {"true", "yes", "on", "1"}, {"false", "no", "off", "0"}


class InterfaceError(ValueError):
    """An interface type or field that does not exist, or a value that does not fit a field."""


def import_interface(name: str, expect: str | None = None) -> tuple[str, type]:
    """``(kind, class)`` for ``pkg/kind/Name`` (or ``pkg.kind.Name``); kind is msg, srv or action."""
    text = str(name).strip()
    parts = re.split(r"[/.]", text)
    if len(parts) != 3 or parts[1] not in KINDS or not all(_IDENT.match(p) for p in parts):
        raise InterfaceError(
            f"{text!r} is not a ROS 2 interface type name: write pkg/msg/Name, pkg/srv/Name or pkg/action/Name"
        )
    pkg, kind, cls_name = parts
    if expect is not None and kind != expect:
        raise InterfaceError(
            f"{text!r} is a {_KIND_WORD[kind]} type; a {_KIND_WORD[expect]} type (pkg/{expect}/Name) is needed here"
        )
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
    except ModuleNotFoundError as exc:
        missing = exc.name or pkg
        raise InterfaceError(
            f"unknown interface type {text!r}: no Python module {missing!r} (is the package installed,"
            " or the ROS 2 workspace sourced?)"
        ) from None
    except Exception as exc:  # a broken generated package
        raise InterfaceError(f"importing {pkg}.{kind} for {text!r} raised {exc!r}") from None
    cls = getattr(module, cls_name, None)
    if not isinstance(cls, type) or not _is_interface(kind, cls):
        known = sorted(n for n, v in vars(module).items() if isinstance(v, type) and _is_interface(kind, v))
        raise InterfaceError(
            f"unknown interface type {text!r}: {pkg}/{kind} has no {cls_name!r} (it has: {', '.join(known) or 'none'})"
        )
    return kind, cls


_KIND_WORD = {"msg": "message", "srv": "service", "action": "action"}


def _is_interface(kind: str, cls: type) -> bool:
    if kind == "msg":
        return hasattr(cls, "get_fields_and_field_types")
    if kind == "srv":
        return hasattr(cls, "Request") and hasattr(cls, "Response")
    return hasattr(cls, "Goal") and hasattr(cls, "Result") and hasattr(cls, "Feedback")


def interface_parts(kind: str, cls: Any) -> dict[str, type]:
    """The message classes of an interface: goal/result/feedback, request/response, or message."""
    if kind == "action":
        return {"goal": cls.Goal, "result": cls.Result, "feedback": cls.Feedback}
    if kind == "srv":
        return {"request": cls.Request, "response": cls.Response}
    return {"message": cls}


def fields_of(msg_cls: Any) -> dict[str, str]:
    """Field name -> ROS type text (``int32``, ``sequence<float>``, ``geometry_msgs/Pose``)."""
    return dict(msg_cls.get_fields_and_field_types())


@dataclass(frozen=True)
class FieldInfo:
    """What a field holds: its ROS type text, and the message class for a nested message."""

    ros_type: str
    msg_cls: type | None = None

    @property
    def is_message(self) -> bool:
        return self.msg_cls is not None and not self.is_container

    @property
    def is_container(self) -> bool:
        return bool(_SEQ.match(self.ros_type) or _ARRAY.match(self.ros_type))

    @property
    def base(self) -> str:
        """The primitive or message type without container or bound."""
        t = self.ros_type
        m = _SEQ.match(t) or _ARRAY.match(t)
        if m:
            t = m.group(1)
        b = _BOUNDED_STR.match(t)
        return b.group(1) if b else t

    @property
    def is_bool(self) -> bool:
        return self.ros_type == "boolean"

    @property
    def is_number(self) -> bool:
        return self.ros_type in _INT_RANGES or self.ros_type in _FLOATS

    @property
    def is_text(self) -> bool:
        return self.base in ("string", "wstring") and not self.is_container


def _message_class(ros_type: str) -> type | None:
    """The class of a nested message type text (``geometry_msgs/Pose``), or None for primitives."""
    if "/" not in ros_type:
        return None
    parts = ros_type.split("/")
    pkg, name = parts[0], parts[-1]
    try:
        module = importlib.import_module(f"{pkg}.msg")
        cls: type = getattr(module, name)  # a message package's module holds its classes
        return cls
    except (ImportError, AttributeError):
        return None


def _element_type(ros_type: str) -> str:
    m = _SEQ.match(ros_type) or _ARRAY.match(ros_type)
    return m.group(1) if m else ros_type


def resolve_field(msg_cls: type, path: tuple[str | int, ...], label: str = "") -> FieldInfo:
    """The `FieldInfo` at ``path`` (names, and indices into sequences), or `InterfaceError`."""
    cls: type | None = msg_cls
    ros_type = ""
    walked: list[str] = []
    for part in path:
        inside = ".".join(walked)
        where = (f"{label} field {inside}" if label else inside) if inside else (label or "the message")
        if isinstance(part, int):
            if not ros_type or not (_SEQ.match(ros_type) or _ARRAY.match(ros_type)):
                raise InterfaceError(f"{where} is not a sequence: [{part}] cannot index it")
            ros_type = _element_type(ros_type)
            cls = _message_class(ros_type)
            walked[-1] += f"[{part}]"
            continue
        if cls is None:
            raise InterfaceError(f"{where} is a {ros_type}, it has no field {part!r}")
        table = fields_of(cls)
        if part not in table:
            known = ", ".join(table) or "none"
            raise InterfaceError(f"no field {part!r} in {where} (its fields: {known})")
        ros_type = table[part]
        cls = _message_class(_element_type(ros_type))
        walked.append(part)
    return FieldInfo(ros_type, cls)


def convert(value: Any, info: FieldInfo, from_text: bool = True) -> Any:
    """``value`` as the field's Python value, or `InterfaceError` saying why it does not fit.

    ``from_text``: text is read as a number or boolean where the field needs one (a parameter
    taken from an executable's name is always text).
    """
    t = info.ros_type
    m = _SEQ.match(t)
    a = _ARRAY.match(t) if not m else None
    container = m or a
    if container is not None:
        if isinstance(value, (bytes, bytearray)) and container.group(1) in ("uint8", "octet", "byte", "char"):
            items: list[Any] = list(value)
        elif isinstance(value, (list, tuple)):
            items = list(value)
        else:
            raise InterfaceError(f"expected a list for a {t} field, got {value!r}")
        if m and m.group(2) is not None and len(items) > int(m.group(2)):
            raise InterfaceError(f"at most {m.group(2)} items fit a {t} field, got {len(items)}")
        if a and len(items) != int(a.group(2)):
            raise InterfaceError(f"exactly {a.group(2)} items fit a {t} field, got {len(items)}")
        elem = FieldInfo(container.group(1), info.msg_cls)
        return [convert(v, elem, from_text) for v in items]
    if info.msg_cls is not None:
        if isinstance(value, info.msg_cls):
            return value
        if not isinstance(value, Mapping):
            raise InterfaceError(f"expected a mapping of fields for a {t} field, got {value!r}")
        msg = info.msg_cls()
        set_fields(msg, {str(k): v for k, v in value.items()}, from_text)
        return msg
    return _primitive(value, t, from_text)


def _primitive(value: Any, t: str, from_text: bool) -> Any:
    if t == "boolean":
        if isinstance(value, bool):
            return value
        if from_text and isinstance(value, str) and value.lower() in _TRUE | _FALSE:
            return value.lower() in _TRUE
        raise InterfaceError(f"expected true or false for a boolean field, got {value!r}")
    if t in _INT_RANGES:
        number: Any = value
        if isinstance(value, str) and from_text:
            try:
                number = int(value.strip())
            except ValueError:
                raise InterfaceError(f"expected an integer for an {t} field, got {value!r}") from None
        elif isinstance(value, (bytes, bytearray)) and len(value) == 1:
            number = value[0]
        if isinstance(number, bool) or not isinstance(number, int):
            if isinstance(number, float) and number.is_integer():
                number = int(number)
            else:
                raise InterfaceError(f"expected an integer for an {t} field, got {value!r}")
        lo, hi = _INT_RANGES[t]
        if not lo <= number <= hi:
            raise InterfaceError(f"{number} is out of range for an {t} field ({lo}..{hi})")
        return number
    if t in _FLOATS:
        if isinstance(value, bool):
            raise InterfaceError(f"expected a number for a {t} field, got {value!r}")
        if isinstance(value, (int, float)):
            return float(value)
        if from_text and isinstance(value, str):
            try:
                return float(value.strip())
            except ValueError:
                pass
        raise InterfaceError(f"expected a number for a {t} field, got {value!r}")
    b = _BOUNDED_STR.match(t)
    if t in ("string", "wstring") or b:
        if isinstance(value, bool) or not isinstance(value, (str, int, float)):
            raise InterfaceError(f"expected text for a {t} field, got {value!r}; quote it")
        text = value if isinstance(value, str) else _number_text(value)
        if b and len(text) > int(b.group(2)):
            raise InterfaceError(f"text of at most {b.group(2)} characters fits a {t} field, got {len(text)}")
        return text
    raise InterfaceError(f"cannot set a field of type {t}")


def _number_text(value: float | int) -> str:
    if isinstance(value, float) and math.isfinite(value) and value.is_integer():
        return str(int(value)) if abs(value) < 1e16 else repr(value)
    return str(value)


def set_fields(msg: Any, values: Mapping[str, Any], from_text: bool = True) -> None:
    """Set dotted field paths (``pose.position.x``) of ``msg``; nested mappings work too."""
    for key, value in values.items():
        path = tuple(key.split("."))
        info = resolve_field(type(msg), path)
        target = msg
        for part in path[:-1]:
            target = getattr(target, part)
        setattr(target, path[-1], convert(value, info, from_text))
