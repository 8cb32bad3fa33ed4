"""The pnpy ROS 2 node: plans run on the robot, watched and controlled over ROS.

    ros2 run pnpy pnpy_ros_node --ros-args -p bindings:=robot.bindings.yaml -p plan_folder:=plans
    pnpy ros run plans/tour.yaml#death --bindings robot.bindings.yaml     # the same, one run

Threads: a `MultiThreadedExecutor` answers ROS (subscriptions, goal responses, results,
feedback, services, the step timer) on its pool; the plan thread (`Supervisor`) plays the token
game, one step each time the ROS timer fires (``rate`` Hz, `RosClock`). ROS calls made by
actions are asynchronous and their answers are picked up at the next step, so nothing blocks
inside a step.

Parameters: ``bindings`` (the bindings file, required), ``plan`` (started at once), ``plan_folder``
(where start requests look for plans; default: the plan's folder, else the working directory),
``rate`` (steps per second, 10), ``store`` (episode store, SQLite), ``policy`` (static, ucbvi,
greedy, random; may be set at run time), ``settings`` (pnpy's settings file: policy, sigma,
optimistic, seed), ``seed``, ``max_seconds`` (0: no limit), ``strict``, ``exit_on_end`` (end the
node when the first plan ends).

Topics and services (relative names resolve in the node's namespace; ``~`` is the node's own):

    ~/status      std_msgs/String  JSON snapshot after each step that changed something (latched)
    ~/events      std_msgs/String  JSON, every run event and the node's notes
    ~/outcome     std_msgs/String  JSON, how each run ended (latched)
    pnp/currentActivePlaces  std_msgs/String  PNP's active places string, every step
    ~/start       std_msgs/String  start a plan by name (the running one is stopped first)
    pnp/planToExec std_msgs/String PNP's start topic: a plan name, or "stop"
    ~/stop        std_srvs/Trigger stop the running plan (its goals are cancelled)
    ~/policy      std_msgs/String  switch the choice policy (also: the `policy` parameter)
"""

from __future__ import annotations

import logging
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from pnpy.core.diagnostics import PlanError
from pnpy.core.plan import Plan
from pnpy.ros.bindings import RosBindings, load_ros_bindings
from pnpy.ros.learning import POLICIES, PolicyControl
from pnpy.ros.plans import PlanFolder
from pnpy.ros.supervisor import RunOutcome, Supervisor, check_binding

__all__ = ["NodeOptions", "Prepared", "main", "prepare", "serve"]

log = logging.getLogger("pnpy.ros.node")

EXIT_OK, EXIT_ERROR, EXIT_USAGE, EXIT_PLAN_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 3, 130
CANCEL_WAIT = 3.0
"""Seconds the node waits, when it shuts down, for servers to answer the cancels it sent."""


class OptionError(ValueError):
    """A parameter value that makes no sense (exit 2)."""


@dataclass
class NodeOptions:
    """The node's parameters (see the module docstring)."""

    bindings: str = ""
    plan: str = ""
    plan_folder: str = ""
    rate: float = 10.0
    store: str = ""
    policy: str = ""
    """Empty: the settings file's policy, else static."""
    settings: str = ""
    seed: int = -1
    """Negative: the settings file's seed, else 0."""
    max_seconds: float = 0.0
    strict: bool = False
    exit_on_end: bool = False

    def check(self) -> None:
        if not self.bindings:
            raise OptionError("the bindings parameter is required (the bindings file, with its ros: section)")
        if not self.rate > 0:
            raise OptionError(f"rate must be > 0 Hz, got {self.rate}")
        if self.max_seconds < 0:
            raise OptionError(f"max_seconds must be >= 0, got {self.max_seconds}")
        if self.policy and self.policy not in POLICIES:
            raise OptionError(f"unknown policy {self.policy!r}; choose one of {', '.join(POLICIES)}")


_DESCRIPTIONS = {
    "bindings": "bindings file (YAML) with its ros: section",
    "plan": "plan started at once (a name in plan_folder, a file, or FILE#instance)",
    "plan_folder": "folder where start requests look for plans",
    "rate": "plan steps per second",
    "store": "episode store (SQLite file) the runs are recorded in",
    "policy": "choice policy: static, ucbvi, greedy or random (may be changed at run time; empty: the settings file's)",
    "settings": "settings file (YAML): policy, sigma, optimistic, seed",
    "seed": "random seed of the learner (negative: the settings file's)",
    "max_seconds": "stop a run after this many seconds (0: no limit)",
    "strict": "upstream PNP's goal/fail rule",
    "exit_on_end": "end the node when the first plan ends",
}


@dataclass
class Prepared:
    """Everything loaded before the node runs: bindings, plans, the first plan, the learner."""

    options: NodeOptions
    bindings: RosBindings
    plans: PlanFolder
    first: Plan | None
    policy: PolicyControl
    store: Any = None
    extra: dict[str, Any] = field(default_factory=dict)

    def close(self) -> None:
        if self.store is not None:
            self.store.close()


def prepare(options: NodeOptions) -> Prepared:
    """Load and check everything that does not need ROS running.

    Raises `PlanError` (a located ``file:line:col: message``: the bindings, a plan, a binding of
    the first plan) or `OptionError`.
    """
    options.check()
    bindings = load_ros_bindings(options.bindings)
    folder = options.plan_folder or None
    plans = PlanFolder(folder)
    first: Plan | None = None
    if options.plan:
        if folder is None and not options.plan.startswith("<"):
            plans = PlanFolder(Path(options.plan.partition("#")[0]).parent)
        first = plans.find(options.plan)
        check_binding(first, bindings)
    known = plans.scan()
    if first is not None:
        plans.add(first)
        known = [first, *[p for p in known if p.name != first.name]]
    store = None
    if options.store:
        from pnpy.learning.store import EpisodeStore, StoreError

        try:
            store = EpisodeStore(options.store)
        except StoreError as exc:
            raise OptionError(f"store: {exc}") from None
    from pnpy.settings import load_settings

    try:
        settings = load_settings(options.settings or None)
    except PlanError:
        if store is not None:
            store.close()
        raise
    seed = options.seed if options.seed >= 0 else settings.seed
    policy = PolicyControl(known, options.policy or settings.policy, seed, store, learner=settings.learner())
    return Prepared(options, bindings, plans, first, policy, store)


# -- the node ---------------------------------------------------------------------------------


class PnpyNode:
    """The rclpy node and everything attached to it (see the module docstring)."""

    def __init__(self, node: Any, prepared: Prepared, sinks: Callable[[], list[Any]] = list) -> None:
        from rclpy.callback_groups import (
            MutuallyExclusiveCallbackGroup,
            ReentrantCallbackGroup,
        )
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from std_msgs.msg import String
        from std_srvs.srv import Trigger

        from pnpy.ros.clock import RosClock
        from pnpy.ros.conditions import EventTopic, FeedbackBoard, TopicConditions
        from pnpy.ros.engagement import RosEngagement, borrowed
        from pnpy.ros.qos import qos_profile

        self.node = node
        self.prepared = prepared
        self._String = String
        self._extra_sinks = sinks
        opts = prepared.options
        io = ReentrantCallbackGroup()
        control = MutuallyExclusiveCallbackGroup()
        self.clock = RosClock(node, opts.rate, MutuallyExclusiveCallbackGroup())
        now = self.clock.now

        self.pub_events = node.create_publisher(
            String, "~/events", QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)
        )
        self.pub_status = node.create_publisher(String, "~/status", qos_profile("latched"))
        self.pub_outcome = node.create_publisher(String, "~/outcome", qos_profile("latched"))
        self.pub_places = node.create_publisher(String, "pnp/currentActivePlaces", qos_profile("default"))

        ros = prepared.bindings.ros
        self.feedback = FeedbackBoard()
        self.conditions = TopicConditions(ros.conditions, now)
        self.conditions.attach(node, io)
        for endpoint in prepared.bindings.endpoints:
            endpoint.feedback = self.feedback
            endpoint.notify = self.note
            endpoint.attach(node, io)
        self.engagement = RosEngagement(ros.engagement, now) if ros.engagement.topic else None
        if self.engagement is not None:
            self.engagement.attach(node, io)
        self.supervisor = Supervisor(
            prepared.bindings,
            prepared.plans,
            prepared.policy,
            self.clock,
            sources=[self.conditions, self.feedback],
            engagement_source=borrowed(self.engagement.source) if self.engagement is not None else None,
            sinks=self._sinks,
            on_outcome=self._outcome,
            note=self.note,
            max_seconds=opts.max_seconds or None,
            strict=opts.strict,
            exit_on_end=opts.exit_on_end,
        )
        self.events = EventTopic(ros.events, self.supervisor.current_kb)
        self.events.attach(node, io)

        node.create_subscription(String, "~/start", self._on_start, 10, callback_group=control)
        node.create_subscription(String, "pnp/planToExec", self._on_plan_to_exec, 10, callback_group=control)
        node.create_subscription(String, "~/policy", self._on_policy, 10, callback_group=control)
        node.create_service(Trigger, "~/stop", self._on_stop, callback_group=control)
        node.add_on_set_parameters_callback(self._on_parameters)
        self._publish_idle()

    # -- publishing -----------------------------------------------------------------------------

    def _send(self, publisher: Any, text: str) -> None:
        msg = self._String()
        msg.data = text
        try:
            publisher.publish(msg)
        except Exception:  # the context is going down
            log.debug("publish failed", exc_info=True)

    def note(self, payload: dict[str, Any]) -> None:
        """Publish one of the node's own notes on ``~/events`` (``t`` added)."""
        from pnpy.ros.status import dumps

        self._send(self.pub_events, dumps({"t": self.clock.now(), **payload}))

    def _sinks(self) -> list[Any]:
        from pnpy.ros.status import StatusSink

        sink = StatusSink(
            lambda text: self._send(self.pub_events, text),
            lambda text: self._send(self.pub_status, text),
            lambda text: self._send(self.pub_places, text),
        )
        return [sink, *self._extra_sinks()]

    def _publish_idle(self) -> None:
        from pnpy.ros.status import dumps

        self._send(
            self.pub_status,
            dumps({"state": "idle", "plan": None, "t": self.clock.now(), "policy": self.prepared.policy.name}),
        )

    def _outcome(self, outcome: RunOutcome) -> None:
        from pnpy.ros.status import dumps

        self._send(self.pub_outcome, dumps(outcome.payload()))
        self._publish_idle()

    # -- control --------------------------------------------------------------------------------

    def _on_start(self, msg: Any) -> None:
        ok, message = self.supervisor.start(str(msg.data))
        (log.info if ok else log.warning)("start %s: %s", msg.data, message)

    def _on_plan_to_exec(self, msg: Any) -> None:
        name = str(msg.data).strip()
        if name == "stop":
            self.supervisor.stop("planToExec stop")
        elif name:
            self._on_start(msg)

    def _on_stop(self, request: Any, response: Any) -> Any:
        response.success, response.message = self.supervisor.stop("~/stop")
        return response

    def _on_policy(self, msg: Any) -> None:
        name = str(msg.data).strip()
        error = self.prepared.policy.request(name)
        if error is not None:
            log.warning("policy %s refused: %s", name, error)
            self.note({"event": "policy_refused", "policy": name, "reason": error})
            return
        self.note({"event": "policy_requested", "policy": name})
        if self.supervisor.current_plan() is None:
            self.prepared.policy.apply_pending()
            self.note({"event": "policy_switched", "policy": name, "step": None})
            self._publish_idle()

    def _on_parameters(self, params: list[Any]) -> Any:
        from rcl_interfaces.msg import SetParametersResult

        for p in params:
            if p.name == "policy":
                error = self.prepared.policy.request(str(p.value))
                if error is not None:
                    return SetParametersResult(successful=False, reason=error)
                self.note({"event": "policy_requested", "policy": str(p.value)})
                if self.supervisor.current_plan() is None:
                    self.prepared.policy.apply_pending()
            elif p.name in _DESCRIPTIONS and p.name != "max_seconds":
                return SetParametersResult(successful=False, reason=f"{p.name} is read at start-up only")
        return SetParametersResult(successful=True)

    # -- life -----------------------------------------------------------------------------------

    def start(self) -> None:
        self.supervisor.start_thread()
        if self.prepared.first is not None:
            self.supervisor.start_plan(self.prepared.first)

    def pending_cancels(self) -> int:
        return sum(e.pending_cancels() for e in self.prepared.bindings.endpoints)

    def close(self, hurry: Callable[[], bool] = lambda: False) -> None:
        """Stop the plan (cancelling goals), wait for the cancels to be answered, release things.

        ``hurry()`` true (a second Ctrl-C) cuts the waiting short.
        """
        self.supervisor.shutdown()
        deadline = time.monotonic() + 10.0
        while not self.supervisor.join(timeout=0.05) and not hurry() and time.monotonic() < deadline:
            pass
        deadline = time.monotonic() + CANCEL_WAIT
        while self.pending_cancels() and not hurry() and time.monotonic() < deadline:
            time.sleep(0.02)
        if self.pending_cancels():
            log.warning("%d goal cancel(s) were not answered before shutdown", self.pending_cancels())
        self.clock.close()
        if self.engagement is not None:
            self.engagement.close()

    def detach(self) -> None:
        """Destroy the endpoints' clients and publishers (after the executor stopped)."""
        for endpoint in self.prepared.bindings.endpoints:
            endpoint.detach(self.node)


def _declare(node: Any, options: NodeOptions) -> NodeOptions:
    """Declare the node's parameters (``options`` as defaults) and read them back."""
    from rcl_interfaces.msg import ParameterDescriptor

    values: dict[str, Any] = {}
    for f in fields(NodeOptions):
        default = getattr(options, f.name)
        descriptor = ParameterDescriptor(description=_DESCRIPTIONS.get(f.name, ""), dynamic_typing=True)
        value = node.declare_parameter(f.name, default, descriptor).value
        values[f.name] = default if value is None else value  # an empty launch argument
    try:
        return replace(options, **{k: type(getattr(options, k))(v) for k, v in values.items()})
    except (TypeError, ValueError) as exc:
        raise OptionError(f"a parameter has a value of the wrong type: {exc}") from None


def serve(
    options: NodeOptions,
    ros_args: Sequence[str] = (),
    prepared: Prepared | None = None,
    sinks: Callable[[], list[Any]] = list,
    node_name: str = "pnpy",
    err: Any = None,
    on_node: Callable[[PnpyNode], None] | None = None,
) -> int:
    """Run the node until it is told to end (or, with ``exit_on_end``, the first plan ends);
    ``on_node`` is called with the node once it is made (the viewer's controls attach there)."""
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.signals import SignalHandlerOptions

    err = err or sys.stderr
    context = Context()
    rclpy.init(
        args=["pnpy", "--ros-args", *ros_args] if ros_args else None,
        context=context,
        signal_handler_options=SignalHandlerOptions.NO,
    )
    node: Any = None
    executor: Any = None
    pnode: PnpyNode | None = None
    spinner: threading.Thread | None = None
    stop = threading.Event()
    signals = {"count": 0}
    try:
        node = rclpy.create_node(node_name, context=context)
        try:
            options = _declare(node, options)
            if prepared is None or prepared.options != options:
                if prepared is not None:
                    prepared.close()
                    prepared = None
                prepared = prepare(options)
        except PlanError as exc:
            print(str(exc), file=err)
            return EXIT_ERROR
        except OptionError as exc:
            print(f"pnpy ros: {exc}", file=err)
            return EXIT_USAGE
        pnode = PnpyNode(node, prepared, sinks)
        if on_node is not None:
            on_node(pnode)
        executor = MultiThreadedExecutor(num_threads=4, context=context)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name="pnpy-ros-executor", daemon=True)
        spinner.start()
        restore = _install_signals(stop, signals)
        try:
            pnode.start()
            while not stop.is_set() and not pnode.supervisor.finished.is_set():
                stop.wait(0.1)
            pnode.close(hurry=lambda: signals["count"] >= 2)
        finally:
            restore()
        if signals["count"]:
            return EXIT_INTERRUPTED if options.exit_on_end else EXIT_OK
        if options.exit_on_end and pnode.supervisor.outcomes:
            last = pnode.supervisor.outcomes[-1]
            if last.stopped == "interrupted":
                return EXIT_INTERRUPTED
            return EXIT_OK if last.result == "goal" else EXIT_PLAN_FAILED
        return EXIT_OK
    finally:
        # Order matters: no callback may run while the entities it uses are destroyed, and
        # every rcl object must go before the context does.
        if executor is not None:
            executor.shutdown(timeout_sec=5.0)
        if spinner is not None:
            spinner.join(timeout=5.0)
        if pnode is not None:
            pnode.detach()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        if prepared is not None:
            prepared.close()


def _install_signals(stop: threading.Event, signals: dict[str, int]) -> Callable[[], None]:
    """SIGINT/SIGTERM end the node cleanly (goals cancelled); a second one skips the waiting."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None
    previous = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

    def handler(signum: int, frame: Any) -> None:
        signals["count"] += 1
        stop.set()

    for s in previous:
        signal.signal(s, handler)

    def restore() -> None:
        for s, h in previous.items():
            signal.signal(s, h)

    return restore


def main(argv: Sequence[str] | None = None) -> int:
    """The ``pnpy_ros_node`` executable: parameters from ``--ros-args``; exit status as `serve`."""
    args = list(sys.argv[1:] if argv is None else argv)
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="[pnpy] %(levelname)s %(name)s: %(message)s")
    logging.getLogger("transitions").setLevel(logging.WARNING)  # the action lifecycle's state machine
    ros_args: list[str] = []
    if "--ros-args" in args:
        i = args.index("--ros-args")
        ros_args, args = args[i + 1 :], args[:i]
    if args:
        print(
            f"pnpy_ros_node: unexpected arguments {' '.join(args)} (parameters go after --ros-args -p name:=value)",
            file=sys.stderr,
        )
        return EXIT_USAGE
    try:
        return serve(NodeOptions(), ros_args)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
