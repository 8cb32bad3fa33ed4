"""Metrics of a museum study from its episode store, as the paper reports them (section V).

Everything is computed from the rows of `pnpy.learning.store.EpisodeStore`: episodes (plan,
policy, outcome, meta {"phase", "week", "exhibits"}), their steps (state keys of
`pnpy.learning.mdp.MdpState.key`) and the engagement measured per action.

Definitions (docs/museum.md, "Reading the figures"):

* a tour is *completed* (the paper's tour success) when its outcome is `ended` after every
  exhibit of the tour was described (`meta["exhibits"]` gives the tour's size; a tour without
  it counts as completed when it ended); it *ended* when its outcome is `ended` at all (it
  reached endTour, perhaps after one exhibit): the `ended_rate`, reported apart;
* an exhibit is *visited* when its describeExhibit started (a step with that action);
  in a store where describeExhibit never is a step (a plan that does not make it a
  learnable action), when its gotoExhibit_k started;
* stop k >= 1 is the k-th such step of a tour, stop 0 its describeTour; the *level* at a
  stop is the engagement level of that step's next state (what the learner saw);
* a tour *continues* after stop k when it reaches stop k + 1 or ends with `ended`;
* *describe more* after stop k: the step after its describeExhibit is describeMoreExhibit
  (stops where the tour ended during describeExhibit made no such choice and are left out);
* the *phase* of a tour is `meta["phase"]`, else its policy; its *condition* is `static`
  for the static and verification phases (or the static policy), else `learned`;
* the *week* is `meta["week"]`, else the week number of `started_at` (seconds / 604800);
* episodes that are `aborted` (their writer died) or still running are left out everywhere
  and counted (`Tours.aborted`, `Tours.running`, `PhaseStats.aborted`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field

from pnpy.core.levels import LEVELS
from pnpy.learning.store import ActionEngagement, EpisodeStore, Step

__all__ = [
    "Exploration",
    "PhaseStats",
    "ReportError",
    "Share",
    "StopInfo",
    "TourRecord",
    "Tours",
    "WeekStats",
    "condition_of",
    "continuation_share",
    "describe_more_share",
    "explored_per_week",
    "exploration",
    "load_tours",
    "phase_table",
    "relative_change",
    "weekly_series",
]

STATIC_PHASES = frozenset({"static", "verification"})
WEEK_SECONDS = 7 * 24 * 3600.0


class ReportError(ValueError):
    """A report that cannot be made (for instance: no finished tours in the store)."""


@dataclass(frozen=True)
class Share:
    """k of n; `share` is None when n is 0."""

    k: int
    n: int

    @property
    def share(self) -> float | None:
        return self.k / self.n if self.n else None


@dataclass(frozen=True)
class StopInfo:
    """One stop a tour reached (stop 0: describeTour)."""

    stop: int
    level: str | None
    continued: bool
    described_more: bool | None = None
    """For stops >= 1: whether describeMoreExhibit followed (None: the tour ended there)."""


@dataclass(frozen=True)
class TourRecord:
    """One finished episode with everything the metrics need."""

    id: int
    plan: str
    policy: str
    phase: str
    week: int
    outcome: str
    n_exhibits: int | None
    steps: tuple[Step, ...]
    engagement: tuple[ActionEngagement, ...]
    stops: tuple[StopInfo, ...] = ()
    stop_kind: str = "describeExhibit"
    """The action whose steps mark the stops (`gotoExhibit` when describeExhibit never is a step)."""

    @property
    def ended(self) -> bool:
        """The tour reached its goal (endTour), after however many exhibits."""
        return self.outcome == "ended"

    @property
    def completed(self) -> bool:
        """The paper's tour success: ended after every exhibit of the tour was described."""
        if not self.ended:
            return False
        return self.n_exhibits is None or self.exhibits_visited >= self.n_exhibits

    @property
    def exhibits_visited(self) -> int:
        is_stop = _is_stop(self.stop_kind)
        return sum(1 for s in self.steps if is_stop(s.action))

    @property
    def condition(self) -> str:
        return condition_of(self)

    def engagement_means(self) -> list[float]:
        return [r.mean for r in self.engagement if r.mean is not None]


@dataclass(frozen=True)
class Tours:
    """The finished tours of a store, plus how many episodes were left out and why."""

    tours: tuple[TourRecord, ...]
    aborted: int = 0
    running: int = 0
    aborted_by_phase: Mapping[str, int] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.tours)

    def __iter__(self) -> Iterator[TourRecord]:
        return iter(self.tours)


Source = EpisodeStore | Tours


def _level(state_key: str) -> str | None:
    """The engagement level field of a state key (plan|flags|previous|level|terminal)."""
    parts = state_key.split("|")
    return parts[3] if len(parts) == 5 and parts[3] in LEVELS else None


def _terminal(state_key: str) -> str | None:
    """The terminal field of a state key (none, ended, stopped, abandoned)."""
    parts = state_key.split("|")
    return parts[4] if len(parts) == 5 else None


def _is_stop(stop_kind: str) -> Callable[[str], bool]:
    """Whether a step's action marks an exhibit stop (`describeExhibit` or `gotoExhibit`)."""
    if stop_kind == "gotoExhibit":
        return lambda action: action.startswith("gotoExhibit_")
    return lambda action: action == stop_kind


def _stops(steps: Sequence[Step], outcome: str, stop_kind: str) -> tuple[StopInfo, ...]:
    """The stops of one tour (see the module docstring)."""
    ended = outcome == "ended"
    is_stop = _is_stop(stop_kind)
    marks: list[tuple[int, int]] = []  # (stop, step position)
    first_intro = next((i for i, s in enumerate(steps) if s.action == "describeTour"), None)
    if first_intro is not None:
        marks.append((0, first_intro))
    for i, s in enumerate(steps):
        if is_stop(s.action):
            marks.append((len(marks) + (0 if first_intro is not None else 1), i))
    described = [i for i, s in enumerate(steps) if is_stop(s.action)]
    out: list[StopInfo] = []
    for stop, i in marks:
        step = steps[i]
        later = any(j > i for j in described)
        more: bool | None = None
        if stop > 0:
            if i + 1 < len(steps):
                more = steps[i + 1].action == "describeMoreExhibit"
            elif _terminal(step.next_state) in (None, "none"):
                more = False  # the episode went on without another learnable action
        out.append(StopInfo(stop, _level(step.next_state), later or ended, more))
    return tuple(out)


def _week(meta: Mapping[str, object], started_at: float) -> int:
    week = meta.get("week")
    if isinstance(week, (int, float)) and not isinstance(week, bool) and math.isfinite(week):
        return int(week)
    return int(started_at // WEEK_SECONDS)


def load_tours(store: EpisodeStore) -> Tours:
    """Read the finished episodes of a store with their steps and engagement records."""
    steps: dict[int, list[Step]] = {}
    stop_kind = "gotoExhibit"
    for s in store.steps():
        steps.setdefault(s.episode_id, []).append(s)
        if s.action == "describeExhibit":
            stop_kind = "describeExhibit"
    engagement: dict[int, list[ActionEngagement]] = {}
    for r in store.action_engagement():
        engagement.setdefault(r.episode_id, []).append(r)
    tours: list[TourRecord] = []
    aborted = running = 0
    aborted_by_phase: dict[str, int] = {}
    for ep in store.episodes():
        phase = str(ep.meta.get("phase") or ep.policy)
        if ep.outcome is None:
            running += 1
            continue
        if ep.outcome == "aborted":
            aborted += 1
            aborted_by_phase[phase] = aborted_by_phase.get(phase, 0) + 1
            continue
        ep_steps = tuple(sorted(steps.get(ep.id, ()), key=lambda s: s.h))
        n = ep.meta.get("exhibits")
        tours.append(
            TourRecord(
                id=ep.id,
                plan=ep.plan,
                policy=ep.policy,
                phase=phase,
                week=_week(ep.meta, ep.started_at),
                outcome=ep.outcome,
                n_exhibits=int(n) if isinstance(n, (int, float)) and not isinstance(n, bool) else None,
                steps=ep_steps,
                engagement=tuple(sorted(engagement.get(ep.id, ()), key=lambda r: r.seq)),
                stops=_stops(ep_steps, ep.outcome, stop_kind),
                stop_kind=stop_kind,
            )
        )
    return Tours(tuple(tours), aborted, running, aborted_by_phase)


def _tours(source: Source) -> Tours:
    return source if isinstance(source, Tours) else load_tours(source)


def condition_of(tour: TourRecord) -> str:
    """`static` for the static and verification phases (or the static policy), else `learned`."""
    if tour.phase in STATIC_PHASES:
        return "static"
    if tour.phase == "learning":
        return "learned"
    return "static" if tour.policy == "static" else "learned"


def _mean(values: Iterable[float]) -> float | None:
    vals = list(values)
    return sum(vals) / len(vals) if vals else None


# ------------------------------------------------------------------------------ phases


@dataclass(frozen=True)
class PhaseStats:
    """The paper's per-phase numbers (engagement_mean None when nothing was measured)."""

    tours: int
    exhibits_mean: float
    completion_rate: float
    """Tours that ended after describing every exhibit (the paper's tour success)."""
    engagement_mean: float | None
    aborted: int = 0
    """Episodes of this phase left out because their writer died."""
    ended_rate: float = 0.0
    """Tours that reached endTour at all (after however many exhibits)."""


def _phase_stats(tours: Sequence[TourRecord], aborted: int = 0) -> PhaseStats:
    n = len(tours)
    return PhaseStats(
        tours=n,
        exhibits_mean=sum(t.exhibits_visited for t in tours) / n if n else 0.0,
        completion_rate=sum(t.completed for t in tours) / n if n else 0.0,
        engagement_mean=_mean(m for t in tours for m in t.engagement_means()),
        aborted=aborted,
        ended_rate=sum(t.ended for t in tours) / n if n else 0.0,
    )


def phase_table(source: Source) -> dict[str, PhaseStats]:
    """Per phase (in order of first appearance): tours, exhibits mean, completion, engagement."""
    data = _tours(source)
    groups: dict[str, list[TourRecord]] = {}
    for t in data:
        groups.setdefault(t.phase, []).append(t)
    for phase in data.aborted_by_phase:
        groups.setdefault(phase, [])
    return {p: _phase_stats(ts, data.aborted_by_phase.get(p, 0)) for p, ts in groups.items()}


def relative_change(
    table: Mapping[str, PhaseStats], phase: str = "learning", baseline: str = "static"
) -> dict[str, float | None]:
    """Change of `phase` against `baseline` in percent (+22.8 means 22.8% more), per metric."""
    if phase not in table or baseline not in table:
        return {"exhibits": None, "completion": None, "ended": None, "engagement": None}
    a, b = table[phase], table[baseline]

    def pct(x: float | None, y: float | None) -> float | None:
        if x is None or y is None or y == 0 or not a.tours or not b.tours:
            return None
        return 100.0 * (x / y - 1.0)

    return {
        "exhibits": pct(a.exhibits_mean, b.exhibits_mean),
        "completion": pct(a.completion_rate, b.completion_rate),
        "ended": pct(a.ended_rate, b.ended_rate),
        "engagement": pct(a.engagement_mean, b.engagement_mean),
    }


# -------------------------------------------------------------------------- exploration


@dataclass(frozen=True)
class Exploration:
    """Distinct (state, action) pairs the tours visited, against the admissible ones."""

    visited: int
    admissible: int | None

    @property
    def share(self) -> float | None:
        return self.visited / self.admissible if self.admissible else None


def _pairs(tour: TourRecord) -> set[tuple[str, str]]:
    return {(s.state, s.action) for s in tour.steps}


def exploration(source: Source, admissible_pairs: int | None) -> Exploration:
    """Share of the admissible state-action pairs ever visited (the museum reached ~13%).

    `admissible_pairs` comes from the caller, e.g. `Deployment.admissible_pairs()`.
    """
    if admissible_pairs is not None and admissible_pairs <= 0:
        raise ValueError(f"admissible_pairs must be > 0, got {admissible_pairs}")
    seen: set[tuple[str, str]] = set()
    for t in _tours(source):
        seen |= _pairs(t)
    return Exploration(len(seen), admissible_pairs)


def explored_per_week(source: Source) -> list[tuple[int, int, int]]:
    """(week, newly explored pairs, cumulative pairs) for every week with tours, in order."""
    data = _tours(source)
    by_week: dict[int, list[TourRecord]] = {}
    for t in data:
        by_week.setdefault(t.week, []).append(t)
    seen: set[tuple[str, str]] = set()
    out: list[tuple[int, int, int]] = []
    for week in sorted(by_week):
        pairs: set[tuple[str, str]] = set()
        for t in sorted(by_week[week], key=lambda t: t.id):
            pairs |= _pairs(t)
        new = pairs - seen
        seen |= new
        out.append((week, len(new), len(seen)))
    return out


# ------------------------------------------------------------------------------- weeks


@dataclass(frozen=True)
class WeekStats:
    """One week of the deployment (the paper's per-week figure)."""

    week: int
    phase: str
    """The phase most of the week's tours had."""
    tours: int
    exhibits_mean: float
    completion_rate: float
    """Tours that ended after every exhibit (the paper's tour success)."""
    engagement_mean: float | None
    engagement_change: float | None
    """Mean change of level (LOW=0, MEDIUM=1, HIGH=2) between consecutive measured actions."""
    change_up: float | None
    change_same: float | None
    change_down: float | None
    new_pairs: int
    cumulative_pairs: int
    ended_rate: float = 0.0
    """Tours that reached endTour at all."""


def _level_changes(tour: TourRecord) -> list[int]:
    levels = [LEVELS.index(r.level) for r in tour.engagement if r.level in LEVELS]
    return [b - a for a, b in zip(levels, levels[1:])]


def weekly_series(source: Source) -> list[WeekStats]:
    """Per week with tours: tours, exhibits, completion, engagement and its change, exploration."""
    data = _tours(source)
    by_week: dict[int, list[TourRecord]] = {}
    for t in data:
        by_week.setdefault(t.week, []).append(t)
    explored = {w: (new, cum) for w, new, cum in explored_per_week(data)}
    out: list[WeekStats] = []
    for week in sorted(by_week):
        tours = by_week[week]
        stats = _phase_stats(tours)
        phases: dict[str, int] = {}
        for t in tours:
            phases[t.phase] = phases.get(t.phase, 0) + 1
        changes = [c for t in tours for c in _level_changes(t)]
        n = len(changes)
        new, cum = explored[week]
        out.append(
            WeekStats(
                week=week,
                phase=max(phases, key=lambda p: (phases[p], p)),
                tours=stats.tours,
                exhibits_mean=stats.exhibits_mean,
                completion_rate=stats.completion_rate,
                engagement_mean=stats.engagement_mean,
                engagement_change=sum(changes) / n if n else None,
                change_up=sum(c > 0 for c in changes) / n if n else None,
                change_same=sum(c == 0 for c in changes) / n if n else None,
                change_down=sum(c < 0 for c in changes) / n if n else None,
                new_pairs=new,
                cumulative_pairs=cum,
                ended_rate=stats.ended_rate,
            )
        )
    return out


# --------------------------------------------------------------- per stop and level

Grouping = Callable[[TourRecord], str | None]


def _tally(items: Iterable[tuple[str, tuple[int, str], bool]]) -> dict[str, dict[tuple[int, str], Share]]:
    counts: dict[str, dict[tuple[int, str], list[int]]] = {}
    for group, key, hit in items:
        c = counts.setdefault(group, {}).setdefault(key, [0, 0])
        c[0] += int(hit)
        c[1] += 1

    def order(kv: tuple[tuple[int, str], list[int]]) -> tuple[int, int]:
        return kv[0][0], LEVELS.index(kv[0][1])

    return {g: {k: Share(*v) for k, v in sorted(cells.items(), key=order)} for g, cells in counts.items()}


def describe_more_share(source: Source, group: Grouping = condition_of) -> dict[str, dict[tuple[int, str], Share]]:
    """Per group (default: static / learned) and (stop >= 1, level): describeExhibits followed by more."""
    return _tally(
        (g, (s.stop, s.level), bool(s.described_more))
        for t in _tours(source)
        if (g := group(t)) is not None
        for s in t.stops
        if s.stop >= 1 and s.level is not None and s.described_more is not None
    )


def continuation_share(source: Source, group: Grouping = condition_of) -> dict[str, dict[tuple[int, str], Share]]:
    """Per group (default: static / learned) and (stop >= 0, level): tours that went on after it."""
    return _tally(
        (g, (s.stop, s.level), s.continued)
        for t in _tours(source)
        if (g := group(t)) is not None
        for s in t.stops
        if s.level is not None
    )
