"""A museum study, seen live by the viewer (`pnpy study --view`).

`StudyWatch` is the study's watch (`pnpy.museum.study.StudyWatch`): one `LiveSink` is added to
every tour's run (the sink follows each new executor: `pnpy.viewer.live`), the tour's engagement
monitor gets the watch's sample deque's ``extend`` as a sample tap, the learning session gets the
sink's choice deque's ``append`` as a choice listener, and each finished tour appends one tuple to
a deque. On the study's thread that is all: C calls and one tuple a tour, nothing named or
serialised.

`StudyFeed` is the server's side: the live feed's frame of the tour running now (its plan, which
changes from tour to tour, its marking, running actions and events), the engagement signal over
the last ``window`` seconds of simulated time, the study's progress (`StudyProgress`: the weekly
figures, updated as tours finish), the phase, and the exploration count: the (state, action)
pairs the tours took, as the report counts them (and the agent's own count, which includes
the evidence it shares between states, read at the poll).
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections import deque
from operator import attrgetter
from typing import TYPE_CHECKING, Any

from pnpy.viewer.live import LiveFeed, LiveSink
from pnpy.viewer.progress import StudyProgress

if TYPE_CHECKING:
    from pnpy.core.plan import Plan
    from pnpy.engagement.base import EngagementSample
    from pnpy.runtime.monitors.engagement import EngagementMonitor

__all__ = ["StudyFeed", "StudyWatch"]

_Tour = tuple[str, int, str | None, int, int | None, frozenset[tuple[str, str]]]
"""A finished tour: (phase, week, outcome, exhibits described, the tour's exhibits, its (state, action) pairs)."""


class StudyWatch:
    """The study's side (see the module docstring); ``samples`` bounds the engagement signal kept."""

    def __init__(self, sink: LiveSink | None = None, samples: int = 1024) -> None:
        self.sink = sink or LiveSink()
        self.samples: deque[EngagementSample] = deque(maxlen=samples)
        self.finished: deque[_Tour] = deque()
        """Every finished tour not yet taken by the feed (unbounded: the figures need them all)."""
        self.plans: dict[str, Plan] = {}
        """The deployment's plans by name (filled when the study starts; the server draws them)."""
        self.session: Any = None
        """The study's `pnpy.learning.session.LearningSession` (typed loosely: the viewer does not
        import the learning layer, nor the museum above it; this class is the museum's
        `StudyWatch` by its shape)."""
        self.total = 0
        self.admissible: int | None = None
        self.phase: tuple[str, str] | None = None
        """(name, policy) of the phase running."""
        self.ended = False

    def study_started(self, session: Any, tours: int, admissible: int | None) -> None:
        self.session, self.total, self.admissible = session, tours, admissible
        self.plans.update(session.deployment.plans)
        session.choice_listeners.append(self.sink.choices.append)

    def phase_started(self, name: str, policy: str) -> None:
        self.phase = (name, policy)

    def study_ended(self) -> None:
        self.ended = True

    def tour_sinks(self, monitor: EngagementMonitor) -> list[Any]:
        monitor.sample_taps.append(self.samples.extend)
        return [self.sink]

    def tour_ended(self, result: Any, meta: dict[str, Any]) -> None:
        week = meta.get("week")
        n_ex = meta.get("exhibits")
        episode = self.session.last_episode if self.session is not None else None
        pairs = frozenset((step.state.key(), step.action) for step in episode.steps) if episode is not None else frozenset()
        self.finished.append((str(meta.get("phase")), week if isinstance(week, int) else 0, result.outcome,
                              result.exhibits, n_ex if isinstance(n_ex, int) else None, pairs))


class StudyFeed(LiveFeed):
    """Frames of a study for the server (see the module docstring); ``window``: seconds of signal."""

    def __init__(self, watch: StudyWatch, window: float = 300.0, tail: int = 48, **options: Any) -> None:
        super().__init__(watch.sink, tail=tail, **options)
        self.study = watch
        self.window = window
        self.progress = StudyProgress()
        self.explored: set[tuple[str, str]] = set()
        """The (state, action) pairs the finished tours took (the report's exploration count)."""

    def poll(self) -> dict[str, Any]:
        frame = super().poll()
        watch = self.study
        try:
            while True:
                phase, week, outcome, exhibits, n_exhibits, pairs = watch.finished.popleft()
                self.progress.add(phase, week, outcome, exhibits, n_exhibits)
                self.explored |= pairs
        except IndexError:
            pass
        now = frame.get("t")
        frame["samples"] = self._signal(now)
        frame["window"] = self.window
        session = watch.session
        running = watch.phase
        frame["study"] = {
            **self.progress.figures(),
            "total": watch.total,
            "phase": running[0] if running else None,
            "policy": running[1] if running else None,
            "explored": len(self.explored),
            "agent_pairs": session.agent.n_visited_pairs if session is not None else 0,
            "admissible": watch.admissible,
            "ended": watch.ended,
        }
        return frame

    def _signal(self, now: float | None) -> list[list[float | None]]:
        """The samples of the last ``window`` seconds up to ``now``, as [t, value] (value None:
        unknown). The simulated tours' monitor polls at action starts and ends, so the window
        ends at the latest sample when that is older than ``now`` (a window of signal, not a
        window with its end not polled yet)."""
        if now is None:
            return []
        samples = list(self.study.samples)  # one C-level copy, in time order
        if samples and samples[-1].t < now:
            now = samples[-1].t
        first = bisect_left(samples, now - self.window, key=_time)
        last = bisect_right(samples, now, lo=first, key=_time)
        return [[s.t, s.value] for s in samples[first:last]]


_time = attrgetter("t")
