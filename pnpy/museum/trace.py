"""The running account of one tour that visitor models are given (`ActionContext`s).

`TourTrace` numbers the stops, remembers where the robot is, whether the visitor asked for
more, and the history of earlier actions, so that every caller (the simulator, the
calibration stand-in, tests) builds contexts the same way.
"""

from __future__ import annotations

from pnpy.museum.exhibits import ExhibitMap, action_kind
from pnpy.museum.visitor import ActionContext, ActionRecord, Visitor, VisitorResponse, mean_engagement

__all__ = ["TourTrace"]


class TourTrace:
    """Builds each action's context for one tour and records how the visitor lived it."""

    def __init__(self, tour: str, n_exhibits: int, t0: float = 0.0) -> None:
        self.tour = tour
        self.n_exhibits = n_exhibits
        self.clock = float(t0)
        self.stops = 0
        self.current: int | None = None
        """The exhibit the robot is at (None before the first walk)."""
        self.visited: list[int] = []
        self.asked_more = False
        self.history: list[ActionRecord] = []
        self.outcome: str | None = None
        """`stopped` / `abandoned` once the visitor dropped out, `ended` after endTour."""

    def context(self, action: str, duration: float, t_start: float | None = None) -> ActionContext:
        """The context of `action` starting now (or at `t_start`) with its nominal duration."""
        kind, target = action_kind(action)
        if kind == "gotoExhibit":
            exhibit, stop = target, self.stops + 1
        elif kind in ("describeExhibit", "describeMoreExhibit"):
            exhibit, stop = self.current, self.stops
        else:
            exhibit, stop = None, self.stops
        return ActionContext(
            tour=self.tour,
            action=action,
            kind=kind,
            exhibit=exhibit,
            t_start=self.clock if t_start is None else float(t_start),
            duration=float(duration),
            stop_index=stop,
            n_exhibits=self.n_exhibits,
            history=tuple(self.history),
            asked_more=self.asked_more,
        )

    def record(self, ctx: ActionContext, resp: VisitorResponse) -> ActionRecord:
        """Account for the action just lived: clock, stop number, asked-more flag, history."""
        end = resp.dropped_at if resp.dropped_at is not None else ctx.t_end
        if ctx.kind == "gotoExhibit":
            self.stops += 1
            self.current = ctx.exhibit
            if ctx.exhibit is not None:
                self.visited.append(ctx.exhibit)
            self.asked_more = False
        elif ctx.kind == "describeExhibit":
            self.asked_more = bool(resp.asks_more) and resp.outcome is None
        rec = ActionRecord(
            action=ctx.action,
            kind=ctx.kind,
            exhibit=ctx.exhibit,
            duration=end - ctx.t_start,
            mean_engagement=mean_engagement(resp.samples),
            asked_more=ctx.kind == "describeExhibit" and self.asked_more,
        )
        self.history.append(rec)
        self.clock = end
        if resp.outcome is not None:
            self.outcome = resp.outcome
        elif ctx.kind == "endTour":
            self.outcome = "ended"
        return rec

    def run(self, visitor: Visitor, action: str, exhibit_map: ExhibitMap) -> tuple[ActionContext, VisitorResponse]:
        """Ask `visitor` about `action` with its nominal duration from the map, and record it."""
        duration = exhibit_map.nominal_seconds(self.tour, action, self.current)
        ctx = self.context(action, duration)
        resp = visitor.respond(ctx)
        self.record(ctx, resp)
        return ctx, resp
