"""What ``--control`` lets the page do: stop the run; for a ROS node also start a plan and switch the policy.

Without ``--control`` the viewer is read-only: the server has no route that changes anything.
With it, the page's buttons post a JSON command to ``/api/control`` and the server calls a
`Controls` object on its own thread. Each command goes through the code the ROS node's control
services use: a stop is the runner's ``request_stop`` (what the node's supervisor calls for a stop
request), applied by the run loop before its next step; a start is the supervisor's ``start``
(the node's ``planToExec`` topic: the plan is found, checked and queued, the running one stopped);
a policy switch is `PolicyControl.request` (the node's ``set_policy`` service), applied by the
plan thread at the start of the next step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

__all__ = ["Controls", "NodeControls", "RunControls"]


class Controls(Protocol):
    """The commands the page may send (each returns at once; the run applies them itself)."""

    def policies(self) -> tuple[str, ...]:
        """The policies the page may switch to (empty: no switch)."""
        ...

    def can_start(self) -> bool:
        """Whether the page may start a plan (a ROS node; a `pnpy run` runs its one plan)."""
        ...

    def start(self, spec: str) -> tuple[bool, str]:
        """Ask for plan ``spec`` (a name or a file, as the node's start request); (accepted, message)."""
        ...

    def stop(self) -> tuple[bool, str]:
        """Ask the run to stop; (whether there was a run to stop, a message for the page)."""
        ...

    def switch_policy(self, name: str) -> str | None:
        """Ask for policy ``name`` from the next step on; an error message, or None."""
        ...


class RunControls:
    """``pnpy run --view --control``: stop the run (`Runner.request_stop`, as a ROS stop request).

    Made before the runner, so the page can say it is controllable from the start: `attach` it."""

    def __init__(self) -> None:
        self.runner: Any = None

    def attach(self, runner: Any) -> None:
        self.runner = runner

    def policies(self) -> tuple[str, ...]:
        return ()

    def can_start(self) -> bool:
        return False

    def start(self, spec: str) -> tuple[bool, str]:
        return False, "pnpy run runs its one plan (pnpy ros run can start another)"

    def stop(self) -> tuple[bool, str]:
        runner = self.runner
        if runner is None or str(runner.executor.status) != "running":
            return False, "no run is going on"
        runner.request_stop()
        return True, f"stopping {runner.plan.name}"

    def switch_policy(self, name: str) -> str | None:
        return "this run cannot switch its policy (pnpy ros run can)"


class NodeControls:
    """``pnpy ros run --view --control``: the node's own start and stop (its supervisor's, as the
    ``planToExec`` topic and the ``~/stop`` service) and policy switch (`PolicyControl.request`,
    as ``~/set_policy``).

    The policy control exists before the node; the supervisor is `attach`ed once it is up."""

    def __init__(self, policy: Any, names: tuple[str, ...]) -> None:
        self._policy = policy
        self._names = names
        self._stop: Callable[[str], tuple[bool, str]] | None = None
        self._start: Callable[[str], tuple[bool, str]] | None = None

    def attach(self, stop: Callable[[str], tuple[bool, str]], start: Callable[[str], tuple[bool, str]] | None = None) -> None:
        self._stop = stop
        self._start = start

    def policies(self) -> tuple[str, ...]:
        return self._names

    def can_start(self) -> bool:
        return True

    def start(self, spec: str) -> tuple[bool, str]:
        if self._start is None:
            return False, "the node is not up yet"
        return self._start(spec)

    def stop(self) -> tuple[bool, str]:
        if self._stop is None:
            return False, "the node is not up yet"
        return self._stop("stop requested from the viewer")

    def switch_policy(self, name: str) -> str | None:
        error = self._policy.request(name)
        return None if error is None else str(error)
