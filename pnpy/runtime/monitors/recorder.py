"""The episode recorder: each run of a plan becomes one episode of the `EpisodeStore`.

On `RunStarted` it begins an episode (plan, policy, start time on the run's clock, meta); every
`ActionEngagement` the engagement monitor publishes is stored with it; `RunEnded` closes it
with the run's outcome (the goal/fail place's name, or ``interrupted``, ``time-limit``,
``deadlock``). The learning layer adds its (state, action, next state, reward) steps to the
same episode through ``recorder.episode_id``, its last step from the ``before_end`` hook. An
episode left open by a run that crashed is closed as ``aborted`` by ``close()`` (or by the store on
its next open, if the process died).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any

from pnpy.runtime.monitors.events import ActionEngagement, RunEnded, RunStarted
from pnpy.runtime.monitors.sink import SinkBase

__all__ = ["EpisodeRecorder"]

log = logging.getLogger("pnpy.monitors.recorder")


class EpisodeRecorder(SinkBase):

    wants = frozenset({RunStarted, RunEnded})  # ActionEngagement comes from the engagement monitor

    """Writes runs into an `pnpy.learning.store.EpisodeStore` (see the module docstring)."""

    def __init__(
        self, store: Any, policy: str | None = None, meta: dict[str, Any] | None = None, engagement: bool = True
    ) -> None:
        self.store = store
        self.policy = policy
        self.meta = dict(meta or {})
        self.engagement = engagement
        self.episode_id: int | None = None
        """The episode being written, or the last one written."""
        self.episodes: list[int] = []
        self.open = False
        self._last_t = 0.0
        self._before_end: list[Callable[[], object]] = []

    def on_event(self, ev: object) -> None:
        if isinstance(ev, RunStarted):
            if self.open:
                self._end("aborted", ev.t)
            meta = {**ev.meta, **self.meta, "source": ev.source}
            self.episode_id = self.store.begin_episode(ev.plan, self.policy or ev.policy, ev.t, meta)
            self.episodes.append(self.episode_id)
            self.open = True
            self._last_t = ev.t
        elif isinstance(ev, ActionEngagement):
            if self.open and self.engagement and self.episode_id is not None:
                self.store.record_action_engagement(
                    self.episode_id, ev.action, ev.place, ev.started_at, ev.ended_at, ev.mean, ev.count, ev.level
                )
                self._last_t = ev.t
        elif isinstance(ev, RunEnded):
            if self.open:
                self._end(ev.outcome or ev.result, ev.t)

    def before_end(self, hook: Callable[[], object]) -> None:
        """Run `hook` once, just before the episode now open is closed (the learning session
        writes its last step there, whatever the order of the run's observers)."""
        self._before_end.append(hook)

    def _end(self, outcome: str, t: float) -> None:
        assert self.episode_id is not None
        hooks, self._before_end = self._before_end, []
        try:
            for hook in hooks:
                hook()
        finally:
            self.open = False
            self.store.end_episode(self.episode_id, outcome, t)

    def close(self) -> None:
        """Close an episode the run left open (as ``aborted``); the store itself stays open."""
        if self.open:
            try:
                self._end("aborted", self._last_t)
            except Exception:
                log.exception("could not close episode %s", self.episode_id)
