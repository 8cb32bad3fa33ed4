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

Modules: `section` (`parse_ros_section`, the top level), `actions`, `conditions` (conditions
and events), `engagement`, `fields` (goal, request and message fields, tables, parameters),
`results` (result tests, a service's success field), `values` (single-value checks) and
`model` (the parsed section's dataclasses and defaults).
"""

from pnpy.ros.config.model import (
    DEFAULT_ENGAGEMENT_TOPIC,
    DEFAULT_EVENTS_TOPIC,
    EngagementConfig,
    EventsConfig,
    FieldValue,
    RosActionBinding,
    RosConfig,
    TopicCondition,
)
from pnpy.ros.config.section import parse_ros_section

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
