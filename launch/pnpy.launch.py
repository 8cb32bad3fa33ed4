"""Launch the pnpy node: plans from a folder, actions bound by a bindings file (docs/ros.md).

    ros2 launch pnpy pnpy.launch.py bindings:=/robot/tour.bindings.yaml plan_folder:=/robot/plans \
        plan:=death policy:=ucbvi store:=/robot/episodes.sqlite

Every argument but ``namespace`` and ``from_path`` is a node parameter of the same name. ``plan``
may be left empty: the node then waits for start requests on ``~/start`` or ``pnp/planToExec``.
``from_path:=true`` runs the ``pnpy_ros_node`` found on PATH (pnpy installed with pip) instead of
the one colcon installed in the workspace.
"""

from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

from launch import LaunchContext, LaunchDescription

ARGUMENTS = {
    "bindings": ("", "bindings file (YAML) with its ros: section"),
    "plan_folder": ("", "folder where start requests look for plans"),
    "plan": ("", "plan started at once (empty: wait for a start request)"),
    "rate": ("10.0", "plan steps per second"),
    "policy": ("static", "choice policy: static, ucbvi, greedy or random"),
    "store": ("", "episode store (SQLite) the runs are recorded in"),
    "namespace": ("", "namespace of the node (and of its pnp/... topics)"),
    "from_path": ("false", "true: run pnpy_ros_node from PATH (a pip install)"),
}
PARAMETERS = ("bindings", "plan_folder", "plan", "policy", "store")


def _node(context: LaunchContext) -> list[Node]:
    from_path = LaunchConfiguration("from_path").perform(context).lower() in ("true", "1", "yes")
    parameters = {name: ParameterValue(LaunchConfiguration(name), value_type=str) for name in PARAMETERS}
    parameters["rate"] = ParameterValue(LaunchConfiguration("rate"), value_type=float)
    return [
        Node(
            package=None if from_path else "pnpy",
            executable="pnpy_ros_node",
            name="pnpy",
            namespace=LaunchConfiguration("namespace"),
            output="screen",
            emulate_tty=True,
            parameters=[parameters],
        )
    ]


def generate_launch_description() -> LaunchDescription:
    args = [
        DeclareLaunchArgument(name, default_value=default, description=doc)
        for name, (default, doc) in ARGUMENTS.items()
    ]
    return LaunchDescription([*args, OpaqueFunction(function=_node)])
