"""A fast stand-in of the museum tours for calibrating visitor models (no executor, no plans).

`simulate_tour` walks a visitor through one tour the way the static policy does
(describeTour, then gotoExhibit_k, describeExhibit, describeMoreExhibit only when asked, for
k = 1..n, then endTour), or in another exhibit order / describe-more rule, by calling the
model directly. `statistics` summarises many such tours as the paper reports the static
deployment; `python -m pnpy.museum.calibration --calibrate` prints them. `TourRun` is one tour
in progress; it can be cloned, so that `pnpy.museum.reference` can branch many policies off
one visitor.

Definitions: an exhibit is *visited* when its describeExhibit starts; a tour is *completed*
(the paper: "tours that terminate after visiting all the stops") when it reached endTour
(outcome `ended`) after describing every exhibit of the tour; `ended_rate` counts the tours
that reached endTour at all. A stop k >= 1 is reached when its describeExhibit starts; stop 0
is describeTour. The level at a stop is that of the mean engagement of its describeExhibit
(describeTour for stop 0). A tour continues after stop k when it reaches stop k + 1 or ends
with endTour.
"""

from __future__ import annotations

import argparse
import copy
import math
import random
import statistics as stats_mod
import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from typing import TypeVar

from pnpy.core.diagnostics import PlanError
from pnpy.core.levels import HIGH, LEVELS, LOW, MEDIUM, level_of
from pnpy.museum.exhibits import ExhibitMap, load_exhibits
from pnpy.museum.trace import TourTrace
from pnpy.museum.visitor import DEFAULT_MODEL, VisitorModel, visitor_model_for_map
from pnpy.report.metrics import Share

__all__ = [
    "MORE_RULES",
    "CalibrationStats",
    "SimTour",
    "StopRecord",
    "TourRun",
    "exhibit_order",
    "format_statistics",
    "gives_more",
    "main",
    "simulate_many",
    "simulate_tour",
    "statistics",
]

#: An exhibit order: "static" (1..n), "nearest" (closest unvisited next), "appeal" (most
#: appealing first), an explicit list of ids, or a function (map, tour) -> ids.
Order = str | Sequence[int] | Callable[[ExhibitMap, str], Sequence[int]]

#: Describe-more rules, each a function of what a learner observes after a describeExhibit:
#: the level of that action's mean engagement (None without samples) and whether the visitor
#: asked for more.
_RULES: dict[str, Callable[[str | None, bool], bool]] = {
    "asked": lambda level, asked: asked,
    "always": lambda level, asked: True,
    "never": lambda level, asked: False,
    "engaged": lambda level, asked: level in (MEDIUM, HIGH),
    "high": lambda level, asked: level == HIGH,
    "asked_or_high": lambda level, asked: asked or level == HIGH,
    "asked_and_engaged": lambda level, asked: asked and level in (MEDIUM, HIGH),
}
MORE_RULES: tuple[str, ...] = tuple(_RULES)


def gives_more(rule: str, level: str | None, asked: bool) -> bool:
    """Whether describe-more rule `rule` says describeMoreExhibit after this describeExhibit."""
    try:
        return _RULES[rule](level, asked)
    except KeyError:
        raise ValueError(f"unknown describe-more rule {rule!r}; use one of {', '.join(MORE_RULES)}") from None


@dataclass(frozen=True)
class StopRecord:
    """One stop a simulated tour reached: its number, its level, whether the tour went on."""

    stop: int
    level: str | None
    continued: bool


@dataclass(frozen=True)
class SimTour:
    """The result of one simulated tour."""

    tour: str
    n_exhibits: int
    outcome: str
    """ended, stopped or abandoned."""
    described: int
    """Exhibits whose describeExhibit started."""
    stops: tuple[StopRecord, ...]
    asked: tuple[tuple[int, str | None, bool], ...]
    """(stop, level, asked for more) of every describeExhibit the visitor stayed through."""
    means: tuple[float, ...]
    """Mean engagement of each action that had samples, in order."""
    drop_kind: str | None = None
    """Kind of the action the visitor dropped out during (None when it ended)."""

    @property
    def ended(self) -> bool:
        """The tour reached endTour (whatever it showed)."""
        return self.outcome == "ended"

    @property
    def completed(self) -> bool:
        """The paper's completion: ended after describing every exhibit of the tour."""
        return self.outcome == "ended" and self.described >= self.n_exhibits


def exhibit_order(order: Order, exhibit_map: ExhibitMap, tour: str) -> list[int]:
    """The exhibit ids a tour visits, in order, for an `Order` spec."""
    t = exhibit_map.tour(tour)
    ids = [e.id for e in t.exhibits]
    if callable(order):
        return list(order(exhibit_map, tour))
    if order == "static":
        return ids
    if order == "appeal":
        return sorted(ids, key=lambda k: -t.exhibit(k).appeal)
    if order == "nearest":
        out: list[int] = []
        here: int | None = None
        left = set(ids)
        while left:
            nxt = min(sorted(left), key=lambda k: exhibit_map.distance(tour, here, k))
            out.append(nxt)
            left.discard(nxt)
            here = nxt
        return out
    if isinstance(order, str):
        raise ValueError(f"unknown order {order!r}; use static, nearest, appeal or a list of ids")
    return [int(k) for k in order]


class TourRun:
    """One tour in progress: a visitor, its trace, and what the stand-in records of it.

    `act(action)` runs one action; `clone()` copies the whole state (the visitor included) so
    that two policies can go on from the same point and see the same visitor.
    """

    def __init__(self, model: VisitorModel, exhibit_map: ExhibitMap, tour: str, rng: random.Random, t0: float = 0.0) -> None:
        self.model = model
        self.exhibit_map = exhibit_map
        self.visitor = model.new_visitor(tour, rng)
        self.trace = TourTrace(tour, exhibit_map.tour(tour).n_exhibits, t0)
        self.levels: list[str | None] = []
        self.asked: list[tuple[int, str | None, bool]] = []
        self.means: list[float] = []
        self.last_level: str | None = None
        """Level of the last action's mean engagement (None without samples)."""
        self.drop_kind: str | None = None

    @property
    def dropped(self) -> bool:
        return self.trace.outcome not in (None, "ended")

    def act(self, action: str) -> bool:
        """Run one action; True while the visitor stays."""
        ctx, resp = self.trace.run(self.visitor, action, self.exhibit_map)
        mean = self.trace.history[-1].mean_engagement
        if mean is not None:
            self.means.append(mean)
        level = self.last_level = None if mean is None else level_of(mean)
        if ctx.kind in ("describeTour", "describeExhibit"):
            self.levels.append(level)
        if ctx.kind == "describeExhibit" and resp.outcome is None:
            self.asked.append((ctx.stop_index, level, self.trace.asked_more))
        if resp.outcome is not None:
            self.drop_kind = ctx.kind
        return resp.outcome is None

    def show(self, exhibit: int, more: str) -> bool:
        """Walk to `exhibit`, describe it, and describe more when rule `more` says so."""
        if not (self.act(f"gotoExhibit_{exhibit}") and self.act("describeExhibit")):
            return False
        if gives_more(more, self.last_level, self.trace.asked_more):
            return self.act("describeMoreExhibit")
        return True

    def clone(self) -> TourRun:
        """An independent copy (the visitor deep-copied; the model and the map shared)."""
        new = copy.copy(self)
        memo: dict[int, object] = {id(self.model): self.model, id(self.exhibit_map): self.exhibit_map}
        for value in getattr(self.visitor, "__dict__", {}).values():
            if type(value) is random.Random:  # copying its state directly is much faster than deepcopy
                twin = random.Random()
                twin.setstate(value.getstate())
                memo[id(value)] = twin
        new.visitor = copy.deepcopy(self.visitor, memo)
        new.trace = copy.copy(self.trace)
        new.trace.__dict__.update({k: list(v) for k, v in vars(self.trace).items() if isinstance(v, list)})
        new.levels, new.asked, new.means = list(self.levels), list(self.asked), list(self.means)
        return new

    def result(self) -> SimTour:
        """The finished tour (call after endTour or a drop-out)."""
        trace = self.trace
        described = sum(1 for r in trace.history if r.kind == "describeExhibit")
        outcome = trace.outcome or "ended"
        levels = self.levels
        stops = tuple(
            StopRecord(k, levels[k] if k < len(levels) else None, described > k or outcome == "ended")
            for k in range(described + 1)
        )
        return SimTour(
            trace.tour, trace.n_exhibits, outcome, described, stops, tuple(self.asked), tuple(self.means), self.drop_kind
        )


def simulate_tour(
    model: VisitorModel,
    exhibit_map: ExhibitMap,
    tour: str,
    rng: random.Random,
    order: Order = "static",
    more: str = "asked",
    t0: float = 0.0,
) -> SimTour:
    """One tour with a fresh visitor: `order` of exhibits, describe-more rule `more`."""
    if more not in MORE_RULES:
        raise ValueError(f"unknown describe-more rule {more!r}; use one of {', '.join(MORE_RULES)}")
    run = TourRun(model, exhibit_map, tour, rng, t0)
    if run.act("describeTour") and all(run.show(k, more) for k in exhibit_order(order, exhibit_map, tour)):
        run.act("endTour")
    return run.result()


def simulate_many(
    model: VisitorModel,
    exhibit_map: ExhibitMap,
    n_tours: int,
    seed: int = 0,
    tours: Sequence[str] | None = None,
    order: Order = "static",
    more: str = "asked",
) -> list[SimTour]:
    """`n_tours` tours, the tour of each drawn uniformly from `tours` (default: all of the map)."""
    rng = random.Random(seed)
    names = list(tours) if tours else list(exhibit_map.tours)
    return [simulate_tour(model, exhibit_map, rng.choice(names), rng, order, more) for _ in range(n_tours)]


# ---------------------------------------------------------------------------- statistics


@dataclass(frozen=True)
class CalibrationStats:
    """What the paper reports of the static tours, measured on simulated ones."""

    tours: int
    completion_rate: float
    """Tours that ended after describing every exhibit (the paper's completion)."""
    ended_rate: float
    """Tours that reached endTour at all (outcome `ended`), whatever they showed."""
    exhibits_mean: float
    """Exhibits described (describeExhibit started) per tour."""
    engagement_mean: float
    continuation_by_stop: dict[int, Share]
    continuation: dict[tuple[int, str], Share]
    """(stop, level) -> tours that continued after that stop."""
    first_low: Share
    first_other: Share
    """Continuation after stop 1 when its level was LOW / MEDIUM or HIGH."""
    dropout_by_level: dict[str, Share]
    """Drop-outs before the next stop, pooled over stops, by the level at the stop."""
    ask_more: dict[tuple[int, str], Share]
    level_shares: dict[str, float]
    change_shares: dict[str, float]
    """Consecutive actions whose level went up / stayed / went down."""
    stopped_share: float
    """Of the drop-outs, the share that pressed stop (the rest walked away)."""
    dropout_kinds: dict[str, int]
    visitor_variance: float
    """Variance over tours of the visitor's mean engagement."""
    completion_by_tour: dict[str, Share] = field(default_factory=dict)
    ended_by_tour: dict[str, Share] = field(default_factory=dict)

    @property
    def first_stop_gap(self) -> float:
        """Continuation after a MEDIUM/HIGH first stop minus after a LOW one (points of share)."""
        a, b = self.first_other.share, self.first_low.share
        return float("nan") if a is None or b is None else a - b


K = TypeVar("K")


def _tally(pairs: Iterable[tuple[K, bool]]) -> dict[K, Share]:
    counts: dict[K, list[int]] = {}
    for key, hit in pairs:
        c = counts.setdefault(key, [0, 0])
        c[0] += int(hit)
        c[1] += 1
    return {key: Share(k, n) for key, (k, n) in sorted(counts.items(), key=lambda kv: str(kv[0]))}


def statistics(results: Sequence[SimTour]) -> CalibrationStats:
    """Summarise simulated tours (ValueError when there are none)."""
    if not results:
        raise ValueError("no simulated tours to summarise")
    n = len(results)
    stops = [s for r in results for s in r.stops]
    all_means = [m for r in results for m in r.means]
    levels = [level_of(m) for m in all_means]
    ups = same = downs = 0
    for r in results:
        idx = [LEVELS.index(level_of(m)) for m in r.means]
        for a, b in zip(idx, idx[1:]):
            ups += b > a
            same += b == a
            downs += b < a
    pairs = max(1, ups + same + downs)
    first = [s for s in stops if s.stop == 1 and s.level is not None]
    drops = [r for r in results if r.outcome != "ended"]
    kinds: dict[str, int] = {}
    for r in drops:
        kinds[r.drop_kind or "?"] = kinds.get(r.drop_kind or "?", 0) + 1
    visitor_means = [sum(r.means) / len(r.means) for r in results if r.means]
    return CalibrationStats(
        tours=n,
        completion_rate=sum(r.completed for r in results) / n,
        ended_rate=sum(r.ended for r in results) / n,
        exhibits_mean=sum(r.described for r in results) / n,
        engagement_mean=sum(all_means) / len(all_means) if all_means else float("nan"),
        continuation_by_stop=_tally((s.stop, s.continued) for s in stops),
        continuation=_tally(((s.stop, s.level), s.continued) for s in stops if s.level is not None),
        first_low=_tally((0, s.continued) for s in first if s.level == LOW).get(0, Share(0, 0)),
        first_other=_tally((0, s.continued) for s in first if s.level != LOW).get(0, Share(0, 0)),
        dropout_by_level=_tally((s.level, not s.continued) for s in stops if s.level is not None),
        ask_more=_tally(((k, lv), a) for r in results for k, lv, a in r.asked if lv is not None),
        level_shares={lv: levels.count(lv) / max(1, len(levels)) for lv in LEVELS},
        change_shares={"up": ups / pairs, "same": same / pairs, "down": downs / pairs},
        stopped_share=sum(r.outcome == "stopped" for r in drops) / max(1, len(drops)),
        dropout_kinds=dict(sorted(kinds.items())),
        visitor_variance=stats_mod.pvariance(visitor_means) if len(visitor_means) > 1 else 0.0,
        completion_by_tour=_tally((r.tour, r.completed) for r in results),
        ended_by_tour=_tally((r.tour, r.ended) for r in results),
    )


def _pct(x: float | None) -> str:
    return "   -" if x is None or (isinstance(x, float) and math.isnan(x)) else f"{100 * x:3.0f}%"


def format_statistics(s: CalibrationStats) -> str:
    """The statistics as a plain-text report (paper targets in brackets)."""
    lines = [
        f"simulated static tours: {s.tours}",
        f"completion rate:        {100 * s.completion_rate:.1f}%   [paper: about 18%] (ended after every exhibit)",
        "  per tour: " + ", ".join(f"{t} {_pct(sh.share)} (n={sh.n})" for t, sh in s.completion_by_tour.items()),
        f"ended rate:             {100 * s.ended_rate:.1f}%   (reached endTour at all)",
        f"exhibits described:     {s.exhibits_mean:.2f} per tour",
        f"engagement mean:        {s.engagement_mean:.3f}",
        f"continuation after stop 1: LOW {_pct(s.first_low.share)} (n={s.first_low.n}),"
        f" MEDIUM/HIGH {_pct(s.first_other.share)} (n={s.first_other.n}),"
        f" gap {100 * s.first_stop_gap:.1f} points   [paper: about 20]",
        "drop-out before the next stop by level: "
        + ", ".join(f"{lv} {_pct(sh.share)} (n={sh.n})" for lv, sh in s.dropout_by_level.items()),
        f"drop-outs pressing stop: {_pct(s.stopped_share)} (the rest walk away); during: "
        + ", ".join(f"{k} {v}" for k, v in s.dropout_kinds.items()),
        "action levels: " + ", ".join(f"{lv} {_pct(v)}" for lv, v in s.level_shares.items()),
        "level change between consecutive actions: " + ", ".join(f"{k} {_pct(v)}" for k, v in s.change_shares.items()),
        f"variance of visitors' mean engagement: {s.visitor_variance:.4f}",
        "",
        "continuation per stop (all levels / LOW / MEDIUM / HIGH):",
    ]
    for stop, sh in s.continuation_by_stop.items():
        cells = [_pct(s.continuation.get((stop, lv), Share(0, 0)).share) for lv in LEVELS]
        lines.append(f"  stop {stop}: {_pct(sh.share)} (n={sh.n:5d})   " + "  ".join(cells))
    lines.append("")
    lines.append("visitor asks for more, per stop (LOW / MEDIUM / HIGH):")
    for stop in sorted({k for k, _ in s.ask_more}):
        cells = [_pct(s.ask_more.get((stop, lv), Share(0, 0)).share) for lv in LEVELS]
        lines.append(f"  stop {stop}: " + "  ".join(cells))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line of `python -m pnpy.museum.calibration`."""
    ap = argparse.ArgumentParser(prog="python -m pnpy.museum.calibration", description=__doc__.splitlines()[0])
    ap.add_argument("--calibrate", action="store_true", help="simulate static tours and print the statistics")
    ap.add_argument("--model", default=DEFAULT_MODEL, help="visitor model as module:Class (default: %(default)s)")
    ap.add_argument("--exhibits", default=None, help="exhibit map (default: plans/museum/exhibits.data.yaml)")
    ap.add_argument("--tours", type=int, default=3000, help="how many tours (default: %(default)s)")
    ap.add_argument("--seed", type=int, default=1, help="random seed (default: %(default)s)")
    ap.add_argument("--order", default="static", help="static, nearest, appeal or ids as 3,1,2 (default: %(default)s)")
    ap.add_argument("--more", default="asked", choices=MORE_RULES, help="when to describe more (default: %(default)s)")
    ap.add_argument("--compare", action="store_true", help="also compare other exhibit orders and describe-more rules")
    args = ap.parse_args(argv)
    if not args.calibrate:
        ap.print_help()
        return 2
    try:
        model = visitor_model_for_map(args.model, args.exhibits)
        exhibit_map = load_exhibits(args.exhibits)
        order = _parse_order(args.order)
        results = simulate_many(model, exhibit_map, args.tours, args.seed, order=order, more=args.more)
    except (ValueError, KeyError, OSError, PlanError) as exc:
        print(f"error: {exc}")
        return 1
    print(f"model: {args.model}   exhibits: {exhibit_map.source}   order: {args.order}   describe more: {args.more}")
    print(format_statistics(statistics(results)))
    if args.compare:
        print("\nother policies (same visitors' model, same seed): completed, ended, exhibits described, engagement")
        for order in ("static", "nearest", "appeal"):
            for rule in MORE_RULES:
                s = statistics(simulate_many(model, exhibit_map, args.tours, args.seed, order=order, more=rule))
                print(
                    f"  order {order:8s} describe more {rule:17s} {_pct(s.completion_rate)}  {_pct(s.ended_rate)}"
                    f"  {s.exhibits_mean:.2f}  {s.engagement_mean:.3f}"
                )
    return 0


def _parse_order(text: str) -> Order:
    """An --order argument: a named order, or exhibit ids separated by commas."""
    if "," not in text and not text.strip().isdigit():
        return text
    try:
        return [int(k) for k in text.split(",") if k.strip()]
    except ValueError:
        raise ValueError(f"--order {text!r}: use static, nearest, appeal or exhibit ids as 3,1,2") from None


if __name__ == "__main__":
    sys.exit(main())
