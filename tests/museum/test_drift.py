"""Visitor models that change with the simulated date."""

from __future__ import annotations

import random

import pytest

from pnpy.museum.drift import WEEK, SlowDriftVisitorModel, StepChangeVisitorModel
from pnpy.museum.exhibits import load_exhibits
from pnpy.museum.visitor import ActionContext, VisitorModel


def _ctx(t: float, exhibit: int = 1) -> ActionContext:
    return ActionContext("art", "describeExhibit", "describe", exhibit, t, 60.0, 1, 5)


def test_the_liked_exhibits_change_places_at_the_change_week() -> None:
    model = StepChangeVisitorModel(change_week=3)
    assert isinstance(model, VisitorModel)
    before, after = model.appeal_at("art", 2.9 * WEEK), model.appeal_at("art", 3 * WEEK)
    assert before == model.base.appeal_of("art")
    assert after == tuple(reversed(before)) and after != before
    art = load_exhibits().tours["art"]
    assert before == tuple(e.appeal for e in art.exhibits)


def test_a_visitor_is_drawn_with_the_appeals_of_its_tour_date() -> None:
    model = StepChangeVisitorModel(change_week=3)
    early = model.new_visitor("art", random.Random(5))
    late = model.new_visitor("art", random.Random(5))
    early.respond(_ctx(1 * WEEK))
    late.respond(_ctx(4 * WEEK))
    # Same draws (same seed), mirrored appeals: exhibit 1 is liked as much as exhibit 5 was.
    assert early.inner is not None and late.inner is not None
    assert early.inner.interest == late.inner.interest
    base, flipped = model.base.appeal_of("art"), model.appeal_at("art", 4 * WEEK)
    taste = [e - a for e, a in zip(early.inner.liking, base)]
    assert late.inner.liking == pytest.approx([min(1.0, max(0.0, f + d)) for f, d in zip(flipped, taste)])
    # The same visitor responds the same way (deterministic from the seed).
    again = model.new_visitor("art", random.Random(5))
    assert again.respond(_ctx(4 * WEEK)) == model.new_visitor("art", random.Random(5)).respond(_ctx(4 * WEEK))


def test_slow_drift_moves_linearly_over_its_weeks() -> None:
    model = SlowDriftVisitorModel(start_week=2, drift_weeks=4)
    base = model.base.appeal_of("tools")
    flipped = tuple(reversed(base))
    assert model.appeal_at("tools", 1 * WEEK) == base
    assert model.appeal_at("tools", 6 * WEEK) == pytest.approx(flipped)
    half = model.appeal_at("tools", 4 * WEEK)
    assert half == pytest.approx([(a + b) / 2 for a, b in zip(base, flipped)])
    assert SlowDriftVisitorModel(start_week=2, drift_weeks=0).share_of_change(2 * WEEK) == 1.0


def test_the_simulator_runs_tours_with_a_drifting_model() -> None:
    from pnpy.learning.mdp import load_deployment
    from pnpy.learning.session import LearningSession
    from pnpy.museum.sim import TourSimulator
    from pnpy.museum.visitor import load_visitor_model
    from tests.helpers import ROOT

    model = load_visitor_model("pnpy.museum.drift:StepChangeVisitorModel", change_week=1)
    dep = load_deployment([str(ROOT / "plans" / "museum" / "tour.yaml")])
    sim = TourSimulator(LearningSession(dep), load_exhibits(), model, seed=2)
    results = [sim.run_tour("art", t) for t in (0.0, 600.0, 2 * WEEK, 2 * WEEK + 600.0)]
    assert all(r.outcome in ("ended", "stopped", "abandoned") for r in results)


def test_the_changed_model_is_what_both_models_become_and_says_nothing_changes() -> None:
    from pnpy.museum.drift import ChangedVisitorModel, ChangingVisitorModel, SlowDriftVisitorModel

    changed, step, slow = ChangedVisitorModel(), StepChangeVisitorModel(), SlowDriftVisitorModel()
    for tour in ("art", "tools"):
        assert changed.appeal_at(tour, 0.0) == step.appeal_at(tour, 30 * WEEK) == pytest.approx(slow.appeal_at(tour, 60 * WEEK))
    assert isinstance(step, ChangingVisitorModel) and isinstance(slow, ChangingVisitorModel)
    assert not isinstance(changed, ChangingVisitorModel)
    assert step.marks() == [(19.0, "the liked exhibits change")]
    assert [w for w, _ in slow.marks()] == [15.0, 41.0]
