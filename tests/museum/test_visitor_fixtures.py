"""Visitor models kept as test fixtures (tests/fixtures/visitors/) and loading models from files.

The five fixture models differ in structure from the default one (groups that vote to leave,
theme- and time-driven visitors, another gallery with crowds, visitors on a time budget,
visitors who follow a tour's story through time). Each is checked for the
interface, reproducibility, plausible static tours, and room for another fixed policy to do
clearly better or worse, so that a learner's results can be re-checked on visitors it was
never tuned to.
"""

from __future__ import annotations

import random
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

from pnpy.museum.calibration import SimTour, simulate_many, statistics
from pnpy.museum.exhibits import ExhibitMap, load_exhibits
from pnpy.museum.trace import TourTrace
from pnpy.museum.visitor import (
    ActionContext,
    VisitorModelError,
    VisitorResponse,
    check_response,
    load_visitor_model,
)
from tests.helpers import FIXTURES as FIXTURE_ROOT
from tests.helpers import ROOT

FIXTURES = FIXTURE_ROOT / "visitors"
GALLERY_B = FIXTURES / "gallery_b.data.yaml"
N_TOURS = 1500

#: name -> (spec relative to the repository root, exhibit map or None for the default)
MODELS: dict[str, tuple[str, Path | None]] = {
    "groups": ("tests/fixtures/visitors/groups.py:GroupVisitorModel", None),
    "themes": ("tests/fixtures/visitors/themes.py:ThemeVisitorModel", None),
    "gallery": ("tests/fixtures/visitors/gallery.py:GalleryVisitorModel", GALLERY_B),
    "budget": ("tests/fixtures/visitors/budget.py:BudgetVisitorModel", None),
    "narrative": ("tests/fixtures/visitors/narrative.py:NarrativeVisitorModel", None),
}


# ----------------------------------------------------------------- loading from a file


def test_file_spec_loads_relative_and_absolute(monkeypatch):
    monkeypatch.chdir(ROOT)
    path_before = list(sys.path)
    rel = load_visitor_model("tests/fixtures/visitors/groups.py:GroupVisitorModel")
    absolute = load_visitor_model(f"{FIXTURES / 'groups.py'}:GroupVisitorModel", child_share=0.1)
    assert sys.path == path_before  # sys.path untouched afterwards
    assert type(rel) is type(absolute)  # one module per file, imported once
    assert absolute.child_share == 0.1
    module = type(rel).__module__
    assert module.startswith("_pnpy_visitor_file_groups_") and module in sys.modules
    assert callable(rel.new_visitor)


def test_file_spec_module_names_are_unique(tmp_path):
    for sub, value in (("a", 1), ("b", 2)):
        (tmp_path / sub).mkdir()
        (tmp_path / sub / "model.py").write_text(
            f"class M:\n    value = {value}\n    def new_visitor(self, tour, rng):\n        return None\n"
        )
    a = load_visitor_model(f"{tmp_path / 'a' / 'model.py'}:M")
    b = load_visitor_model(f"{tmp_path / 'b' / 'model.py'}:M")
    assert (a.value, b.value) == (1, 2)
    assert type(a).__module__ != type(b).__module__
    assert "model" not in sys.modules or sys.modules["model"] is not sys.modules[type(a).__module__]


@pytest.mark.parametrize(
    "spec, message",
    [
        ("tests/fixtures/visitors/nope.py:Model", "no such file"),
        ("tests/fixtures/visitors/groups.py:NoSuchModel", "has no 'NoSuchModel'"),
        ("tests/fixtures/visitors/groups.py:", "expected 'module:Class'"),
    ],
)
def test_file_spec_errors_are_one_line(monkeypatch, spec, message):
    monkeypatch.chdir(ROOT)
    with pytest.raises(VisitorModelError, match=message) as info:
        load_visitor_model(spec)
    assert "\n" not in str(info.value)


def test_file_that_fails_to_import_is_one_line_error(tmp_path):
    bad = tmp_path / "broken.py"
    bad.write_text("import no_such_module_anywhere\n")
    path_before = list(sys.path)
    with pytest.raises(VisitorModelError, match="cannot import") as info:
        load_visitor_model(f"{bad}:Model")
    assert "\n" not in str(info.value)
    assert sys.path == path_before
    assert not any(name.startswith("_pnpy_visitor_file_broken_") for name in sys.modules)


def test_module_specs_still_load():
    model = load_visitor_model("pnpy.museum.visitor:DefaultVisitorModel", interest_mean=0.4)
    assert model.interest_mean == 0.4
    with pytest.raises(VisitorModelError, match="cannot import"):
        load_visitor_model("pnpy.no_such_module:Model")


# ------------------------------------------------------------------------ gallery B map


def test_gallery_b_matches_the_default_tours():
    default, other = load_exhibits(), load_exhibits(GALLERY_B)
    assert list(other.tours) == list(default.tours)
    for name, tour in default.tours.items():
        b = other.tour(name)
        assert b.n_exhibits == tour.n_exhibits
        assert [e.position for e in b.exhibits] != [e.position for e in tour.exhibits]
        assert [e.words for e in b.exhibits] != [e.words for e in tour.exhibits]
        assert [e.appeal for e in b.exhibits] != [e.appeal for e in tour.exhibits]
    assert other.tour("death").n_exhibits == 6


# ------------------------------------------------------------------------ the models


@dataclass
class CheckedVisitor:
    """Wraps a visitor and checks every response against the interface."""

    inner: object
    counts: dict[str, int]

    def respond(self, ctx: ActionContext) -> VisitorResponse:
        resp = self.inner.respond(ctx)
        check_response(ctx, resp)
        self.counts[ctx.kind] = self.counts.get(ctx.kind, 0) + 1
        return resp


@dataclass
class CheckedModel:
    """Wraps a model so that each of its visitors is a CheckedVisitor."""

    inner: object
    counts: dict[str, int]

    def new_visitor(self, tour: str, rng: random.Random) -> CheckedVisitor:
        return CheckedVisitor(self.inner.new_visitor(tour, rng), self.counts)


@dataclass(frozen=True)
class Runs:
    """One model's seeded stand-in tours: static, and two other fixed policies."""

    name: str
    model: object
    exhibit_map: ExhibitMap
    static: list[SimTour]
    counts: dict[str, int]
    others: dict[tuple[str, str], list[SimTour]]


_RUNS: dict[str, Runs] = {}


def runs(name: str) -> Runs:
    """Simulate a model's tours once per test session (static checked on every response)."""
    if name not in _RUNS:
        spec, exhibits = MODELS[name]
        model = load_visitor_model(str(ROOT / spec.split(":")[0]) + ":" + spec.split(":")[1])
        exhibit_map = load_exhibits(exhibits)
        counts: dict[str, int] = {}
        static = simulate_many(CheckedModel(model, counts), exhibit_map, N_TOURS, seed=3)
        others = {
            (order, more): simulate_many(model, exhibit_map, N_TOURS, seed=3, order=order, more=more)
            for order, more in (("nearest", "asked"), ("static", "always"))
        }
        _RUNS[name] = Runs(name, model, exhibit_map, static, counts, others)
    return _RUNS[name]


def exhibits_mean(tours: list[SimTour]) -> float:
    return sum(t.described for t in tours) / len(tours)


@pytest.mark.parametrize("name", list(MODELS))
def test_model_keeps_the_interface(name):
    r = runs(name)
    # every kind of the static tour was asked (and checked); drop-outs happened
    assert {"describeTour", "gotoExhibit", "describeExhibit", "describeMoreExhibit", "endTour"} <= set(r.counts)
    assert {t.outcome for t in r.static} == {"ended", "stopped", "abandoned"}
    for order, more in r.others:
        assert order in ("nearest", "static") and more in ("asked", "always")


@pytest.mark.parametrize("name", list(MODELS))
def test_model_is_reproducible_and_visitors_differ(name):
    r = runs(name)
    a = simulate_many(r.model, r.exhibit_map, 60, seed=21)
    b = simulate_many(r.model, r.exhibit_map, 60, seed=21)
    c = simulate_many(r.model, r.exhibit_map, 60, seed=22)
    assert a == b
    assert a != c
    # one visitor, same seed: the same responses; another seed: other ones
    def live(seed: int) -> list[VisitorResponse]:
        visitor = r.model.new_visitor("art", random.Random(seed))
        trace = TourTrace("art", r.exhibit_map.tour("art").n_exhibits)
        out = []
        for action in ("describeTour", "gotoExhibit_1", "describeExhibit"):
            _, resp = trace.run(visitor, action, r.exhibit_map)
            out.append(resp)
            if resp.outcome is not None:
                break
        return out

    assert live(5) == live(5)
    assert live(5) != live(6)
    s = statistics(r.static)
    assert s.visitor_variance > 0.01  # visitors differ in how engaged they are


@pytest.mark.parametrize("name", list(MODELS))
def test_static_tours_look_plausible(name):
    s = statistics(runs(name).static)
    assert 0.08 <= s.completion_rate <= 0.30
    assert 1.3 <= s.exhibits_mean <= 3.0
    # most drop-outs early ...
    drops = [t for t in runs(name).static if t.outcome != "ended"]
    early = sum(t.described <= 1 for t in drops) / len(drops)
    assert early > 0.5
    late = [sh.share for stop, sh in s.continuation_by_stop.items() if stop >= 3 and sh.n >= 50]
    assert (s.continuation_by_stop[0].share + s.continuation_by_stop[1].share) / 2 < sum(late) / len(late) - 0.04
    # ... or at low engagement
    by_level = s.dropout_by_level
    assert by_level["LOW"].share > by_level["MEDIUM"].share > by_level["HIGH"].share
    assert s.first_stop_gap > 0.08
    assert 0.1 < s.stopped_share < 0.6


@pytest.mark.parametrize("name", list(MODELS))
def test_other_fixed_policies_differ_clearly(name):
    r = runs(name)
    base = exhibits_mean(r.static)
    other = {key: exhibits_mean(tours) for key, tours in r.others.items()}
    # a shorter order is better, but not extremely so; always saying more is worse
    assert base + 0.15 <= other[("nearest", "asked")] <= 1.6 * base
    assert other[("static", "always")] <= base - 0.15


@pytest.mark.parametrize("name", list(MODELS))
def test_waiting_is_not_free(name):
    """Visitors kept waiting at the start lose engagement and many leave."""
    r = runs(name)
    rng = random.Random(9)
    left, first, last = 0, [], []
    for _ in range(300):
        tour = rng.choice(list(r.exhibit_map.tours))
        visitor = r.model.new_visitor(tour, random.Random(rng.getrandbits(32)))
        trace = TourTrace(tour, r.exhibit_map.tour(tour).n_exhibits)
        for _ in range(5):
            ctx, resp = trace.run(visitor, "doNothing", r.exhibit_map)
            check_response(ctx, resp)
            if resp.outcome is not None:
                left += 1
                break
        else:
            first.append(trace.history[0].mean_engagement)
            last.append(trace.history[-1].mean_engagement)
    assert left / 300 > 0.15
    assert len(last) >= 20
    assert sum(last) / len(last) < sum(first) / len(first) - 0.01
