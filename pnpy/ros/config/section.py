"""The whole ``ros:`` section: `parse_ros_section` reads its top level and hands each part to
its parser (`actions`, `conditions`, `engagement`)."""

from __future__ import annotations

from pnpy.core.located_yaml import Node
from pnpy.ros.config.actions import parse_action
from pnpy.ros.config.conditions import parse_condition, parse_events
from pnpy.ros.config.engagement import parse_engagement
from pnpy.ros.config.model import RosConfig
from pnpy.ros.config.values import ABSENT, seconds
from pnpy.runtime.actions.bindings import BindingError, no_unknown

_SECTION_KEYS = {"actions", "conditions", "events", "engagement", "server_timeout", "stale"}


def parse_ros_section(node: Node | None, source: str = "<bindings>") -> RosConfig:
    """Parse and check a ``ros:`` node (None: the defaults)."""
    cfg = RosConfig()
    if node is None or node.value is None:
        cfg.engagement = parse_engagement(None, cfg)
        return cfg
    if not node.is_mapping:
        raise BindingError("ros: must be a mapping (actions, conditions, events, engagement)", node.loc)
    top: dict[str, Node] = node.value
    no_unknown(top, _SECTION_KEYS, "ros:")
    if "server_timeout" in top:
        cfg.server_timeout = seconds(top["server_timeout"], "server_timeout")
    if "stale" in top:
        cfg.stale = seconds(top["stale"], "stale", allow_none=True)
    actions = top.get("actions")
    if actions is not None and actions.value is not None:
        if not actions.is_mapping:
            raise BindingError("ros.actions must map action names or globs to ROS bindings", actions.loc)
        for pattern, entry in actions.value.items():
            cfg.actions.append(parse_action(pattern, entry, cfg))
    conditions = top.get("conditions")
    if conditions is not None and conditions.value is not None:
        if not conditions.is_mapping:
            raise BindingError("ros.conditions must map guard atoms to topic tests", conditions.loc)
        for atom, entry in conditions.value.items():
            cfg.conditions.append(parse_condition(atom, entry, cfg))
    if "events" in top:
        cfg.events = parse_events(top["events"])
    cfg.engagement = parse_engagement(top.get("engagement", ABSENT), cfg)
    return cfg
