"""The few QoS profiles a bindings file can name: ``default``, ``sensor`` and ``latched``.

* ``default``: reliable, volatile, depth 10 (ROS 2's default);
* ``sensor``: best effort, depth 5 -- a subscription of this kind matches any publisher, reliable
  or not, so it is the default for condition and engagement topics;
* ``latched``: reliable, transient local, depth 1 -- late subscribers get the last message
  (pnpy's own ``~/status`` and ``~/outcome`` are published this way).
"""

from __future__ import annotations

from typing import Any

__all__ = ["qos_profile"]


def qos_profile(name: str) -> Any:
    """The rclpy ``QoSProfile`` called ``name``."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    if name == "sensor":
        return QoSProfile(depth=5, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)
    if name == "latched":
        return QoSProfile(
            depth=1,
            history=HistoryPolicy.KEEP_LAST,
            reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL,
        )
    if name == "default":
        return QoSProfile(depth=10, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)
    raise ValueError(f"unknown QoS profile {name!r}")
