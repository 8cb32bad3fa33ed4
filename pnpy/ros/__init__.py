"""The ROS 2 bridge: run plans on a robot through rclpy (see docs/ros.md).

* `pnpy.ros.node` -- the pnpy node (``pnpy ros run``, the ``pnpy_ros_node`` executable);
* `pnpy.ros.bindings` / `pnpy.ros.config` -- bindings files with a ``ros:`` section: plan actions
  as ROS 2 action goals, service calls or topic messages, guard atoms from topics, events,
  engagement;
* `pnpy.ros.actions`, `conditions`, `engagement`, `status`, `clock`, `learning`, `supervisor` --
  the pieces the node is made of.

Importing this package imports no ROS: only the modules that talk to ROS (the node, the clock,
the endpoints when attached) import rclpy, when they are used. The rest of pnpy never imports
pnpy.ros.
"""
