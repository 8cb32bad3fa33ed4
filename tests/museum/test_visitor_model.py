"""The museum's exhibit map and simulated visitors: interface, calibration to the paper."""

from __future__ import annotations

import random
import textwrap

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.museum.calibration import exhibit_order, simulate_many, simulate_tour, statistics
from pnpy.museum.calibration import main as calibrate_main
from pnpy.museum.exhibits import Exhibit, ExhibitError, ExhibitMap, Tour, action_kind, load_exhibits
from pnpy.museum.trace import TourTrace
from pnpy.museum.visitor import (
    ActionContext,
    DefaultVisitorModel,
    VisitorModelError,
    VisitorResponse,
    check_response,
    level_of,
    load_visitor_model,
)

N_TOURS = 3000


@pytest.fixture(scope="module")
def exhibit_map() -> ExhibitMap:
    return load_exhibits()


@pytest.fixture(scope="module")
def static_tours(exhibit_map):
    """3000 static tours of the default model (fixed seed)."""
    return simulate_many(DefaultVisitorModel(), exhibit_map, N_TOURS, seed=11)


@pytest.fixture(scope="module")
def static_stats(static_tours):
    return statistics(static_tours)


# ------------------------------------------------------------------------- exhibit map


def test_default_map_has_the_papers_tours(exhibit_map):
    assert set(exhibit_map.tours) == {"death", "tools", "religion", "art"}
    assert exhibit_map.tour("death").n_exhibits == 6
    assert all(exhibit_map.tour(t).n_exhibits == 5 for t in ("tools", "religion", "art"))
    assert exhibit_map.robot_speed == pytest.approx(0.4)
    assert exhibit_map.speech_rate == pytest.approx(2.3)
    for tour in exhibit_map.tours.values():
        assert [e.id for e in tour.exhibits] == list(range(1, tour.n_exhibits + 1))
        assert len({e.appeal for e in tour.exhibits}) > 1  # some exhibits attract more than others


def test_durations_follow_distance_and_word_counts():
    tour = Tour(
        "t",
        "T",
        intro_words=46,
        exhibits=(Exhibit(1, "a", (3.0, 4.0), words=23, more_words=69), Exhibit(2, "b", (3.0, 0.0), 10, 20)),
        start=(0.0, 0.0),
    )
    m = ExhibitMap({"t": tour}, robot_speed=0.5, speech_rate=2.3, path_factor=1.0, wait_seconds=5.0, goodbye_words=23)
    assert m.walk_seconds("t", None, 1) == pytest.approx(10.0)  # 5 m at 0.5 m/s
    assert m.walk_seconds("t", 1, 2) == pytest.approx(8.0)
    assert m.speech_seconds("t", "describeTour") == pytest.approx(20.0)
    assert m.speech_seconds("t", "describeExhibit", 1) == pytest.approx(10.0)
    assert m.speech_seconds("t", "describeMoreExhibit", 1) == pytest.approx(30.0)
    assert m.speech_seconds("t", "doNothing") == pytest.approx(5.0)
    assert m.speech_seconds("t", "endTour") == pytest.approx(10.0)
    assert m.nominal_seconds("t", "gotoExhibit_2", current=1) == pytest.approx(8.0)
    with pytest.raises(ValueError):
        m.speech_seconds("t", "gotoExhibit_1")
    with pytest.raises(KeyError, match="tours: t"):
        m.tour("nope")


def test_action_kind_parses_table_one():
    assert action_kind("gotoExhibit_3") == ("gotoExhibit", 3)
    assert action_kind("describeMoreExhibit") == ("describeMoreExhibit", None)
    with pytest.raises(ValueError, match="unknown tour action"):
        action_kind("dance")


def test_bad_exhibit_map_error_names_file_and_line(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(
        textwrap.dedent(
            """\
            robot_speed: 0.4
            tours:
              art:
                intro_words: 10
                exhibits:
                  - {id: 1, name: a, position: [1, 2], words: 10, more_words: 5}
                  - {id: 2, name: b, position: [1], words: 10, more_words: 5}
            """
        )
    )
    with pytest.raises(ExhibitError) as err:
        load_exhibits(path)
    assert f"{path}:7:" in str(err.value) and "position" in str(err.value)
    path.write_text(
        "tours:\n  art:\n    intro_words: 10\n    exhibits:\n"
        "      - {id: 2, name: a, position: [0, 0], words: 1, more_words: 1}\n"
        "      - {id: 2, name: b, position: [1, 0], words: 1, more_words: 1}\n"
    )
    with pytest.raises(ExhibitError, match="two exhibits with id 2") as err:
        load_exhibits(path)
    assert f"{path}:6:" in str(err.value)
    with pytest.raises(ExhibitError, match="cannot read"):
        load_exhibits(tmp_path / "missing.yaml")


# ------------------------------------------------------------------------- interface


def test_level_bins_match_the_paper():
    assert level_of(0.0) == "LOW" and level_of(1 / 3) == "LOW"
    assert level_of(0.34) == "MEDIUM" and level_of(2 / 3) == "MEDIUM"
    assert level_of(0.67) == "HIGH" and level_of(1.0) == "HIGH"


def test_load_visitor_model_default_and_params():
    model = load_visitor_model()
    assert isinstance(model, DefaultVisitorModel)
    tuned = load_visitor_model("pnpy.museum.visitor:DefaultVisitorModel", base_hazard=0.0)
    assert tuned.base_hazard == 0.0


@pytest.mark.parametrize(
    "spec, message",
    [
        ("no_colon", "expected 'module:Class'"),
        ("pnpy.museum.nosuchmodule:X", "cannot import"),
        ("pnpy.museum.visitor:NoSuchModel", "has no 'NoSuchModel'"),
        ("pnpy.museum.visitor:level_of", "bad parameters"),
    ],
)
def test_load_visitor_model_errors_are_one_line(spec, message):
    with pytest.raises(VisitorModelError, match=message) as err:
        load_visitor_model(spec)
    assert "\n" not in str(err.value)


def test_custom_model_plugs_in(tmp_path, monkeypatch, exhibit_map):
    (tmp_path / "my_visitors.py").write_text(
        textwrap.dedent(
            """\
            from pnpy.museum.visitor import VisitorResponse

            class Bored:
                def respond(self, ctx):
                    return VisitorResponse(((ctx.t_start, 0.1),), leave_at=ctx.t_start)

            class BoredModel:
                def new_visitor(self, tour, rng):
                    return Bored()
            """
        )
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    model = load_visitor_model("my_visitors:BoredModel")
    result = simulate_tour(model, exhibit_map, "art", random.Random(0))
    assert result.outcome == "abandoned" and result.described == 0 and result.drop_kind == "describeTour"


def test_trace_numbers_stops_and_remembers_requests():
    trace = TourTrace("art", 5)
    ctx = trace.context("describeTour", 40.0)
    assert (ctx.kind, ctx.stop_index, ctx.exhibit, ctx.t_start) == ("describeTour", 0, None, 0.0)
    trace.record(ctx, VisitorResponse(((20.0, 0.5),)))
    goto = trace.context("gotoExhibit_3", 30.0)
    assert (goto.kind, goto.exhibit, goto.stop_index, goto.t_start) == ("gotoExhibit", 3, 1, 40.0)
    trace.record(goto, VisitorResponse(((50.0, 0.4),)))
    desc = trace.context("describeExhibit", 60.0)
    assert (desc.exhibit, desc.stop_index, desc.asked_more) == (3, 1, False)
    trace.record(desc, VisitorResponse(((100.0, 0.8),), asks_more=True))
    more = trace.context("describeMoreExhibit", 50.0)
    assert more.asked_more and more.exhibit == 3 and len(more.history) == 3
    assert more.history[-1].asked_more and more.history[-1].mean_engagement == pytest.approx(0.8)
    trace.record(more, VisitorResponse(((140.0, 0.7),), stop_at=140.0))
    assert trace.outcome == "stopped" and trace.clock == pytest.approx(140.0)
    assert trace.history[-1].duration == pytest.approx(10.0)


class CheckingModel:
    """Wraps a model and checks every response against the interface."""

    def __init__(self, inner):
        self.inner, self.responses = inner, 0

    def new_visitor(self, tour, rng):
        visitor, owner = self.inner.new_visitor(tour, rng), self

        class Checked:
            def respond(self, ctx):
                resp = visitor.respond(ctx)
                check_response(ctx, resp)
                assert all(0.0 <= v <= 1.0 for _, v in resp.samples)
                assert all(ctx.t_start <= t <= ctx.t_end for t, _ in resp.samples)
                for at in (resp.stop_at, resp.leave_at):
                    assert at is None or ctx.t_start <= at <= ctx.t_end
                assert resp.stop_at is None or resp.leave_at is None
                if resp.dropped_at is not None:
                    assert all(t <= resp.dropped_at for t, _ in resp.samples)
                owner.responses += 1
                return resp

        return Checked()


@pytest.mark.parametrize("more", ["asked", "always"])
def test_responses_respect_the_interface(exhibit_map, more):
    model = CheckingModel(DefaultVisitorModel())
    for order in ("static", "nearest"):
        simulate_many(model, exhibit_map, 300, seed=3, order=order, more=more)
    assert model.responses > 1000


def test_samples_are_about_one_hertz_and_zero_length_actions_work():
    visitor = DefaultVisitorModel(base_hazard=0.0).new_visitor("art", random.Random(1))
    ctx = ActionContext("art", "describeExhibit", "describeExhibit", 2, 100.0, 30.0, 1, 5)
    resp = visitor.respond(ctx)
    assert len(resp.samples) == 30 and resp.outcome is None
    empty = visitor.respond(ActionContext("art", "doNothing", "doNothing", None, 130.0, 0.0, 1, 5))
    assert len(empty.samples) == 1 and empty.samples[0][0] == pytest.approx(130.0)


# ------------------------------------------------------------------- reproducibility


def test_same_seed_same_visitor(exhibit_map):
    ctxs = [
        ActionContext("death", "describeTour", "describeTour", None, 0.0, 45.0, 0, 6),
        ActionContext("death", "gotoExhibit_1", "gotoExhibit", 1, 45.0, 20.0, 1, 6),
        ActionContext("death", "describeExhibit", "describeExhibit", 1, 65.0, 60.0, 1, 6),
    ]
    model = DefaultVisitorModel()

    def run(seed):
        v = model.new_visitor("death", random.Random(seed))
        return [v.respond(c) for c in ctxs]

    assert run(7) == run(7)
    assert run(7) != run(8)
    assert simulate_many(model, exhibit_map, 200, seed=5) == simulate_many(model, exhibit_map, 200, seed=5)


def test_visitors_differ(static_stats, exhibit_map):
    assert static_stats.visitor_variance > 0.005
    model = DefaultVisitorModel()
    interests = {round(model.new_visitor("art", random.Random(s)).interest, 6) for s in range(50)}
    assert len(interests) > 40


# ------------------------------------------------------------------------ calibration


def test_completion_rate_is_like_the_static_deployment(static_stats, static_tours, exhibit_map):
    """Ended = reached endTour; completed (the paper) = ended after describing every exhibit."""
    assert 0.14 <= static_stats.ended_rate <= 0.22
    assert static_stats.completion_rate <= static_stats.ended_rate
    complete = [r.outcome == "ended" and r.described == exhibit_map.tour(r.tour).n_exhibits for r in static_tours]
    assert static_stats.completion_rate == pytest.approx(sum(complete) / len(static_tours))
    for tour, share in static_stats.completion_by_tour.items():
        mine = [c for r, c in zip(static_tours, complete) if r.tour == tour]
        assert (share.k, share.n) == (sum(mine), len(mine))


def test_a_tour_that_skips_exhibits_ends_without_completing(exhibit_map):
    """An explicit order of two exhibits of five: tours end, none completes."""
    results = simulate_many(DefaultVisitorModel(), exhibit_map, 300, seed=12, tours=["art"], order=[3, 1])
    s = statistics(results)
    assert s.ended_rate > 0.2 and s.completion_rate == 0.0
    assert max(r.described for r in results) == 2 and s.ended_by_tour["art"].n == 300


@pytest.mark.parametrize("rule", ["engaged", "high", "asked_or_high", "asked_and_engaged"])
def test_describe_more_rules_follow_the_observed_level(exhibit_map, rule):
    """Describe more after a describeExhibit exactly when the rule says so of its level and request."""
    from pnpy.museum.calibration import gives_more

    seen = {"more": 0, "none": 0}

    class Spy:
        def new_visitor(self, tour, rng):
            inner = DefaultVisitorModel().new_visitor(tour, rng)
            last: dict = {}

            class V:
                def respond(self, ctx):
                    if ctx.kind in ("gotoExhibit", "endTour") and "desc" in last:
                        level, asked = last.pop("desc")
                        assert not gives_more(rule, level, asked)
                        seen["none"] += 1
                    if ctx.kind == "describeMoreExhibit":
                        level, asked = last.pop("desc")
                        assert gives_more(rule, level, asked) and ctx.asked_more == asked
                        seen["more"] += 1
                    resp = inner.respond(ctx)
                    if ctx.kind == "describeExhibit" and resp.outcome is None:
                        mean = sum(v for _, v in resp.samples) / len(resp.samples)
                        last["desc"] = (level_of(mean), resp.asks_more)
                    return resp

            return V()

    simulate_many(Spy(), exhibit_map, 200, seed=14, more=rule)
    assert seen["more"] > 10 and seen["none"] > 10


def test_low_first_stop_costs_continuation(static_stats):
    assert static_stats.first_low.n >= 100 and static_stats.first_other.n >= 100
    assert static_stats.first_stop_gap >= 0.12


def test_dropouts_happen_early(static_stats):
    by_stop = static_stats.continuation_by_stop

    def hazard(stops):
        k = sum(by_stop[s].n - by_stop[s].k for s in stops if s in by_stop)
        n = sum(by_stop[s].n for s in stops if s in by_stop)
        return k / n

    assert hazard([0, 1]) > hazard([4, 5, 6]) + 0.05


def test_dropouts_happen_at_low_engagement(static_stats):
    drop = static_stats.dropout_by_level
    assert drop["LOW"].share > drop["MEDIUM"].share > drop["HIGH"].share
    assert drop["LOW"].share > drop["HIGH"].share + 0.15


def test_most_dropouts_walk_away(static_stats):
    assert 0.05 < static_stats.stopped_share < 0.5


def test_engaged_visitors_ask_for_more_more_often(static_stats):
    asks = static_stats.ask_more

    def share(level):
        k = sum(v.k for (_, lv), v in asks.items() if lv == level)
        return k / sum(v.n for (_, lv), v in asks.items() if lv == level)

    assert share("HIGH") > share("LOW")


def _line_map(spacing: float) -> ExhibitMap:
    exhibits = tuple(Exhibit(k, f"e{k}", (spacing * k, 0.0), 130, 110, 0.5) for k in range(1, 6))
    return ExhibitMap({"line": Tour("line", "Line", 100, exhibits, (0.0, 0.0))}, robot_speed=0.4, speech_rate=2.3)


def test_longer_walks_lose_more_visitors():
    model = DefaultVisitorModel(appeal={"line": (0.5,) * 5})
    near = statistics(simulate_many(model, _line_map(4.0), 2000, seed=21))
    far = statistics(simulate_many(model, _line_map(16.0), 2000, seed=21))
    assert far.completion_rate < near.completion_rate - 0.05
    assert far.exhibits_mean < near.exhibits_mean


def test_order_and_extra_information_matter(exhibit_map):
    """There is something to learn: shorter walks help, unrequested long speeches hurt."""
    model = DefaultVisitorModel()
    static = statistics(simulate_many(model, exhibit_map, 2000, seed=31))
    nearest = statistics(simulate_many(model, exhibit_map, 2000, seed=31, order="nearest"))
    always = statistics(simulate_many(model, exhibit_map, 2000, seed=31, more="always"))
    assert nearest.completion_rate > static.completion_rate + 0.03
    assert always.completion_rate < static.completion_rate - 0.02
    assert exhibit_order("nearest", exhibit_map, "death") != [1, 2, 3, 4, 5, 6]


def test_calibrate_script_prints_the_statistics(capsys):
    assert calibrate_main(["--calibrate", "--tours", "200", "--seed", "2"]) == 0
    out = capsys.readouterr().out
    assert "completion rate" in out and "ended rate" in out and "continuation after stop 1" in out and "stop 0" in out
    assert calibrate_main(["--calibrate", "--tours", "50", "--order", "3,1,2", "--more", "high"]) == 0
    assert "order: 3,1,2" in capsys.readouterr().out
    assert calibrate_main(["--calibrate", "--tours", "10", "--model", "nope"]) == 1
    assert "expected 'module:Class'" in capsys.readouterr().out

KINDS = ["doNothing", "describeTour", "gotoExhibit", "describeExhibit", "describeMoreExhibit", "endTour"]


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    plan=st.lists(
        st.tuples(st.sampled_from(KINDS), st.floats(0.0, 200.0), st.integers(0, 6), st.booleans()),
        min_size=1,
        max_size=8,
    ),
    t0=st.floats(-1e4, 1e6),
)
def test_any_action_sequence_gets_valid_responses(seed, plan, t0):
    model = DefaultVisitorModel(base_hazard=0.01)  # drop-outs often, to exercise them
    visitor = model.new_visitor("death", random.Random(seed))
    t = t0
    for kind, duration, stop, asked in plan:
        exhibit = max(1, stop) if kind in ("gotoExhibit", "describeExhibit", "describeMoreExhibit") else None
        action = f"gotoExhibit_{exhibit}" if kind == "gotoExhibit" else kind
        ctx = ActionContext("death", action, kind, exhibit, t, duration, stop, 6, (), asked)
        resp = visitor.respond(ctx)
        check_response(ctx, resp, slack=1e-6)
        if resp.outcome is not None:
            assert kind != "endTour"
            break
        t = ctx.t_end
