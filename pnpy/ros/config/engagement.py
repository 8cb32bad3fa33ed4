"""``ros.engagement``: where engagement comes from, a number topic or camera images through
pnpy's estimator."""

from __future__ import annotations

from typing import Any

from pnpy.core.located_yaml import Node
from pnpy.ros.config.model import EngagementConfig, RosConfig
from pnpy.ros.config.values import ABSENT, interface_type, qos_name, ros_name, seconds
from pnpy.ros.expr import ExprError, parse_test
from pnpy.ros.interfaces import InterfaceError, import_interface, resolve_field
from pnpy.runtime.actions.bindings import BindingError, no_unknown

_ENGAGEMENT_KEYS = {"topic", "type", "field", "model", "rate", "device", "qos", "stale"}
_IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")


def parse_engagement(n: Any, cfg: RosConfig) -> EngagementConfig:
    out = EngagementConfig()
    if n is None or n is ABSENT:
        out.msg_cls = import_interface(out.type_name)[1]
        return out
    if n.value is None:
        return EngagementConfig(topic=None)
    f: dict[str, Node]
    if isinstance(n.value, str):
        f = {"topic": n}
    elif n.is_mapping:
        f = n.value
        no_unknown(f, _ENGAGEMENT_KEYS, "engagement")
    else:
        raise BindingError("engagement: is a topic name, a mapping (topic, type, field, model, rate) or null", n.loc)
    out.location = n.loc
    if "topic" in f:
        out.topic = ros_name(f["topic"], "engagement topic")
    if "type" in f:
        _, cls, out.type_name = interface_type(f["type"], "msg")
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
            info = resolve_field(out.msg_cls, out.path, out.type_name)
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
        out.stale = seconds(f["stale"], "stale") or 1.0
    out.qos = qos_name(f.get("qos"), out.qos)
    return out
