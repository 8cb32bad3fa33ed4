"""Plan actions that are ROS 2 action goals, service calls or topic messages.

One `Endpoint` per binding holds the client (or publisher), created on the node at start-up and
shared by every instance. The action classes follow pnpy's action API: every ROS call is
asynchronous and every answer arrives in a callback on an executor thread, which only *reports*
(``succeed``/``fail``); the report is applied at the action's next step on the plan's thread.
Nothing waits inside a step.

Action goals (`GoalAction`):

* start: build the goal from the instance's parameters; if the server is not there yet, wait for
  it (re-checked every step) at most ``server_timeout`` seconds, then fail with ``timeout``;
* the goal is rejected: fail ``rejected``; the result says aborted or canceled: fail ``aborted``
  / ``canceled``; succeeded: set the ``result:`` fluents, finish;
* the result does not come within ``result_timeout`` seconds of sending the goal, or the whole
  action outlives its ``timeout`` (the adapter's, waiting for the server included): fail with
  ``timeout``, and the goal is cancelled; the server vanishes from the ROS graph while the goal runs: fail
  ``lost`` (how soon depends on the middleware noticing, seconds to tens of seconds);
* interrupt, end or stop: cancel the goal (``cancel_goal_async``); the cancel is tracked until
  the server answers, a resume sends a new goal only after that answer, and the node waits for
  outstanding cancels before it shuts down.

Service calls (`ServiceCall`) wait for the service the same way; a response whose ``success``
field is false fails the action (reason ``failed: <message>``). Topic actions (`TopicPublish`)
publish one message at start and finish at their next step (or after ``hold`` seconds).
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Callable
from functools import partial
from typing import Any, ClassVar

from pnpy.ros.config import RosActionBinding
from pnpy.ros.expr import read_path
from pnpy.runtime.actions.api import Action, ActionContext, ActionFailed
from pnpy.runtime.actions.params import Param

__all__ = ["Endpoint", "GoalAction", "ServiceCall", "TopicPublish", "action_class"]

log = logging.getLogger("pnpy.ros.actions")

LOST_AFTER = 1.0
"""Seconds a goal's server must be missing from the graph before the goal counts as lost."""

_IDLE, _WAITING, _SENT, _ACTIVE = "idle", "waiting", "sent", "active"

Note = Callable[[dict[str, Any]], None]

_NO_ANSWER: Any = object()
"""What `RosAction._answer` gives for an attempt that is over or a call that raised."""


class Endpoint:
    """The ROS side of one binding: an action client, a service client or a publisher."""

    def __init__(self, binding: RosActionBinding) -> None:
        self.binding = binding
        self.client: Any = None
        self.publisher: Any = None
        self.feedback: Any = None
        """A `FeedbackBoard` the goal feedback goes to (set by the node)."""
        self.notify: Note | None = None
        """Where ROS-side notes go (the node publishes them on ``~/events``)."""
        self._lock = threading.Lock()
        self._cancels: set[Any] = set()

    # -- wiring ---------------------------------------------------------------------------------

    def attach(self, node: Any, callback_group: Any = None) -> None:
        """Create the client or publisher on ``node`` (once, at start-up)."""
        b = self.binding
        if b.kind == "action":
            from rclpy.action.client import ActionClient  # where it is defined (rclpy.action re-exports it implicitly)

            self.client = ActionClient(node, b.interface, b.name, callback_group=callback_group)
        elif b.kind == "srv":
            self.client = node.create_client(b.interface, b.name, callback_group=callback_group)
        else:
            from pnpy.ros.qos import qos_profile

            self.publisher = node.create_publisher(b.msg_cls, b.name, qos_profile(b.qos))

    def detach(self, node: Any) -> None:
        """Destroy the client or publisher (the node is going down)."""
        try:
            if self.binding.kind == "action" and self.client is not None:
                self.client.destroy()
            elif self.binding.kind == "srv" and self.client is not None:
                node.destroy_client(self.client)
            elif self.publisher is not None:
                node.destroy_publisher(self.publisher)
        except Exception:
            log.debug("could not destroy the endpoint of %s", self.binding.pattern, exc_info=True)
        self.client = self.publisher = None

    @property
    def attached(self) -> bool:
        return self.client is not None or self.publisher is not None

    def ready(self) -> bool:
        """Whether the server (or service) is in the ROS graph; a topic is always ready."""
        if self.binding.kind == "action":
            return bool(self.client.server_is_ready())
        if self.binding.kind == "srv":
            return bool(self.client.service_is_ready())
        return True

    # -- cancels ----------------------------------------------------------------------------------

    def cancel(self, handle: Any, name: str) -> Any:
        """Ask the server to cancel ``handle``'s goal; returns the future of its answer."""
        future = handle.cancel_goal_async()
        with self._lock:
            self._cancels.add(future)
        self.note("cancel_requested", name)
        future.add_done_callback(partial(self._cancel_answered, name))
        return future

    def _cancel_answered(self, name: str, future: Any) -> None:
        with self._lock:
            self._cancels.discard(future)
        try:
            answer = future.result()
            accepted = bool(getattr(answer, "goals_canceling", None))
            code = int(getattr(answer, "return_code", 0))
        except Exception as exc:  # the node is going down
            self.note("cancel_answered", name, accepted=False, error=repr(exc))
            return
        self.note("cancel_answered", name, accepted=accepted, return_code=code)

    def pending_cancels(self) -> int:
        """Cancels sent and not yet answered."""
        with self._lock:
            return len(self._cancels)

    def note(self, kind: str, action: str, **data: Any) -> None:
        if self.notify is not None:
            try:
                self.notify(
                    {
                        "event": kind,
                        "action": action,
                        "binding": self.binding.pattern,
                        "ros_name": self.binding.name,
                        **data,
                    }
                )
            except Exception:
                log.debug("note %s dropped", kind, exc_info=True)


class RosAction(Action):
    """Shared plumbing of the ROS-backed actions: the endpoint, generations, waiting."""

    endpoint: ClassVar[Endpoint]

    def __init__(self, ctx: ActionContext) -> None:
        super().__init__(ctx)
        self._ros_lock = threading.Lock()
        self._gen = 0
        self._phase = _IDLE
        self._wait_from = 0.0
        self._sent_at = 0.0
        self._msg: Any = None

    @property
    def binding(self) -> RosActionBinding:
        return self.endpoint.binding

    def _check_attached(self) -> None:
        if not self.endpoint.attached:
            raise ActionFailed("no ROS node: run the plan with `pnpy ros run`")

    def _new_attempt(self) -> int:
        with self._ros_lock:
            self._gen += 1
            self._phase = _WAITING
            gen = self._gen
        self._wait_from = self.clock.now()
        return gen

    def _current(self, gen: int) -> bool:
        with self._ros_lock:
            return gen == self._gen

    def _claim_send(self) -> int | None:
        """Move a waiting attempt to sent and stamp the time; its generation, or None when it is
        not waiting (it was sent already, or dropped)."""
        with self._ros_lock:
            if self._phase != _WAITING:
                return None
            self._phase = _SENT
            gen = self._gen
        self._sent_at = self.clock.now()
        return gen

    def _answer(self, gen: int, future: Any) -> Any:
        """The result of ``future`` for attempt ``gen``; `_NO_ANSWER` when that attempt is over,
        or when the call raised (the exception is reported as the action's outcome)."""
        if not self._current(gen):
            return _NO_ANSWER
        try:
            return future.result()
        except Exception as exc:
            self.report_exception(exc)
            return _NO_ANSWER

    def _waited_too_long(self) -> bool:
        return self.clock.now() - self._wait_from >= self.binding.server_timeout

    def _check_result_time(self) -> None:
        limit = self.binding.result_timeout
        if limit is not None and self.clock.now() - self._sent_at >= limit:
            self.log.warning("%s: no result from %s within %.3g s", self.name, self.binding.name, limit)
            raise ActionFailed("timeout")

    def _set_fluents(self, msg: Any) -> None:
        if self.kb is None:
            return
        for fluent, test in self.binding.result:
            self.kb.set(fluent, test.evaluate(msg))


class GoalAction(RosAction):
    """A ROS 2 action goal (see the module docstring)."""

    def __init__(self, ctx: ActionContext) -> None:
        super().__init__(ctx)
        self._handle: Any = None
        self._cancel: Any = None
        self._lost_since: float | None = None

    def on_start(self) -> None:
        self._begin()

    def on_resume(self) -> None:
        self._begin()

    def on_step(self) -> None:
        phase = self._phase
        if phase == _WAITING:
            self._try_send()
            if self._phase == _WAITING and self._waited_too_long():
                what = "its previous goal's cancel" if self._cancel_pending() else f"action server {self.binding.name}"
                self.log.warning("%s: %s did not answer within %.3g s", self.name, what, self.binding.server_timeout)
                raise ActionFailed("timeout")
        elif phase in (_SENT, _ACTIVE):
            self._check_result_time()
            self._check_lost()

    def on_interrupt(self) -> None:
        self._drop()

    def on_stop(self, status: str, reason: str | None) -> None:
        if status != "finished":
            self._drop()
            self._clear_feedback()  # a finished goal's last feedback stays readable

    # -- internals ----------------------------------------------------------------------------

    def _begin(self) -> None:
        self._check_attached()
        self._new_attempt()
        self._lost_since = None
        self._clear_feedback()
        self._msg = self.binding.build(self.args)
        self._try_send()

    def _clear_feedback(self) -> None:
        board = self.endpoint.feedback
        if board is not None:
            board.clear(self.name)

    def _cancel_pending(self) -> bool:
        return self._cancel is not None and not self._cancel.done()

    def _try_send(self) -> None:
        if self._cancel_pending() or not self.endpoint.ready():
            return
        gen = self._claim_send()
        if gen is None:
            return
        future = self.endpoint.client.send_goal_async(self._msg, feedback_callback=partial(self._on_feedback, gen))
        self.endpoint.note("goal_sent", self.name)
        future.add_done_callback(partial(self._on_goal_response, gen))

    def _on_goal_response(self, gen: int, future: Any) -> None:
        try:
            handle = future.result()
        except Exception as exc:
            if self._current(gen):
                self.report_exception(exc)
            return
        with self._ros_lock:
            current = gen == self._gen
            if current and handle is not None and handle.accepted:
                self._handle = handle
                self._phase = _ACTIVE
        if not current:
            if handle is not None and handle.accepted:  # a goal nobody wants any more
                self._cancel = self.endpoint.cancel(handle, self.name)
            return
        if handle is None or not handle.accepted:
            self.endpoint.note("goal_rejected", self.name)
            self.fail("rejected")
            return
        handle.get_result_async().add_done_callback(partial(self._on_result, gen))

    def _on_result(self, gen: int, future: Any) -> None:
        response = self._answer(gen, future)
        if response is _NO_ANSWER:
            return
        from action_msgs.msg import GoalStatus

        status = int(response.status)
        self.endpoint.note("goal_result", self.name, status=_STATUS.get(status, str(status)))
        if status == GoalStatus.STATUS_SUCCEEDED:
            self._set_fluents(response.result)
            self.succeed()
        elif status == GoalStatus.STATUS_ABORTED:
            self.fail("aborted")
        elif status == GoalStatus.STATUS_CANCELED:
            self.fail("canceled")
        else:
            self.fail(f"status {_STATUS.get(status, status)}")

    def _on_feedback(self, gen: int, message: Any) -> None:
        board = self.endpoint.feedback
        if board is not None and self._current(gen):
            board.update(self.name, self.ctx.action or self.name, getattr(message, "feedback", message))

    def _drop(self) -> None:
        """Forget the current goal and cancel it on the server (asynchronously)."""
        with self._ros_lock:
            self._gen += 1
            handle, self._handle = self._handle, None
            self._phase = _IDLE
        if handle is not None:
            self._cancel = self.endpoint.cancel(handle, self.name)

    def _check_lost(self) -> None:
        if self.endpoint.ready():
            self._lost_since = None
            return
        now = self.clock.now()
        if self._lost_since is None:
            self._lost_since = now
        elif now - self._lost_since >= LOST_AFTER:
            self.log.warning("%s: action server %s left the ROS graph during the goal", self.name, self.binding.name)
            raise ActionFailed("lost")


_STATUS = {0: "unknown", 1: "accepted", 2: "executing", 3: "canceling", 4: "succeeded", 5: "canceled", 6: "aborted"}


class ServiceCall(RosAction):
    """A ROS 2 service call (see the module docstring)."""

    def __init__(self, ctx: ActionContext) -> None:
        super().__init__(ctx)
        self._future: Any = None

    def on_start(self) -> None:
        self._begin()

    def on_resume(self) -> None:
        self._begin()

    def on_step(self) -> None:
        if self._phase == _WAITING:
            self._try_call()
            if self._phase == _WAITING and self._waited_too_long():
                self.log.warning(
                    "%s: service %s did not appear within %.3g s",
                    self.name,
                    self.binding.name,
                    self.binding.server_timeout,
                )
                raise ActionFailed("timeout")
        elif self._phase == _SENT:
            self._check_result_time()

    def on_interrupt(self) -> None:
        self._drop()

    def on_stop(self, status: str, reason: str | None) -> None:
        if status != "finished":
            self._drop()

    def _begin(self) -> None:
        self._check_attached()
        self._new_attempt()
        self._msg = self.binding.build(self.args)
        self._try_call()

    def _try_call(self) -> None:
        if not self.endpoint.ready():
            return
        gen = self._claim_send()
        if gen is None:
            return
        self._future = self.endpoint.client.call_async(self._msg)
        self._future.add_done_callback(partial(self._on_response, gen))

    def _on_response(self, gen: int, future: Any) -> None:
        response = self._answer(gen, future)
        if response is _NO_ANSWER:
            return
        if response is None:
            self.fail("failed")
            return
        if self.binding.success is not None:
            try:
                ok = read_path(response, self.binding.success)
            except (AttributeError, IndexError):
                ok = False
            if ok is not True:
                message = str(getattr(response, "message", "") or "").strip()
                self.fail(f"failed: {message}" if message else "failed")
                return
        self._set_fluents(response)
        self.succeed()

    def _drop(self) -> None:
        with self._ros_lock:
            self._gen += 1
            self._phase = _IDLE
            future, self._future = self._future, None
        if future is not None and not future.done():
            try:
                self.endpoint.client.remove_pending_request(future)
            except Exception:
                log.debug("could not drop a pending service request", exc_info=True)


class TopicPublish(RosAction):
    """Publishes one message at start (and at resume); finishes after ``hold`` seconds."""

    def on_start(self) -> None:
        self._publish()

    def on_resume(self) -> None:
        self._publish()

    def on_step(self) -> None:
        if self.elapsed >= self.binding.hold:
            self.succeed()

    def _publish(self) -> None:
        self._check_attached()
        self.endpoint.publisher.publish(self.binding.build(self.args))
        self.endpoint.note("published", self.name)


_BASES: dict[str, type[RosAction]] = {"action": GoalAction, "srv": ServiceCall, "msg": TopicPublish}
_UNSAFE = re.compile(r"[^A-Za-z0-9_]")


def action_class(endpoint: Endpoint) -> type[RosAction]:
    """The `Action` subclass for one binding: its parameters, positional names and endpoint."""
    b = endpoint.binding
    params = {name: Param(Any, default=default, doc=f"used by {b.name}") for name, default in b.params.items()}
    name = "Ros_" + _UNSAFE.sub("_", b.pattern)
    return type(
        name,
        (_BASES[b.kind],),
        {
            "endpoint": endpoint,
            "params": params,
            "positional": b.positional,
            "action_name": b.pattern,
            "__doc__": f"{b.kind_word} {b.type_name} on {b.name} (bound to {b.pattern})",
            "__module__": __name__,
        },
    )
