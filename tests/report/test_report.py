"""Reports of a museum study: metrics from hand-made episodes of a real store, and figures."""

from __future__ import annotations

import pytest

from pnpy.learning.store import EpisodeStore
from pnpy.report import (
    ReportError,
    continuation_share,
    describe_more_share,
    exploration,
    explored_per_week,
    format_table,
    load_tours,
    phase_table,
    relative_change,
    weekly_series,
    write_figures,
)
from pnpy.report.__main__ import main as report_main
from pnpy.report.metrics import Share

H, M, L = "HIGH", "MEDIUM", "LOW"


def _key(plan: str, flags: list[int], previous: str, level: str, terminal: str) -> str:
    return f"{plan}|{''.join(map(str, flags))}|{previous}|{level}|{terminal}"


def record(store, plan, policy, phase, week, steps, outcome, t0=0.0):
    """Write one tour: steps are (action, level, mean); mean None = no engagement samples."""
    n = 6 if plan == "death" else 5
    ep = store.begin_episode(plan, policy, t0, meta={"phase": phase, "week": week, "exhibits": n})
    flags, prev, level, t = [0] * 6, "doNothing", M, t0
    for h, (action, lv, mean) in enumerate(steps):
        state = _key(plan, flags, prev, level, "none")
        if action.startswith("gotoExhibit_"):
            flags[int(action.split("_")[1]) - 1] = 1
        last = h == len(steps) - 1
        terminal = outcome if last and outcome in ("ended", "stopped", "abandoned") else "none"
        level = lv if mean is not None else level
        store.record_step(ep, h, state, action, _key(plan, flags, action, level, terminal), 0.5, policy, t)
        if mean is None:
            store.record_action_engagement(ep, action, "p", t, t + 10, None, 0, None)
        else:
            store.record_action_engagement(ep, action, "p", t, t + 10, mean, 10, lv)
        prev, t = action, t + 10
    store.end_episode(ep, outcome, t)
    return ep


FULL_TOOLS = [("describeTour", H, 0.7)]
for _k in range(1, 6):
    FULL_TOOLS += [(f"gotoExhibit_{_k}", M, 0.6), ("describeExhibit", H, 0.8)]
FULL_TOOLS += [("endTour", H, 0.9)]


@pytest.fixture
def store(tmp_path):
    """Eight hand-made tours (one aborted) and one still running; numbers worked out below."""
    with EpisodeStore(tmp_path / "study.db") as s:
        # week 1, static
        record(s, "art", "static", "static", 1, [
            ("describeTour", M, 0.5), ("gotoExhibit_1", M, 0.4), ("describeExhibit", H, 0.8),
            ("describeMoreExhibit", H, 0.9), ("gotoExhibit_2", L, 0.2), ("describeExhibit", L, 0.3),
            ("gotoExhibit_3", L, 0.1),
        ], "abandoned")  # E1
        record(s, "art", "static", "static", 1, [("describeTour", L, 0.3)], "stopped")  # E2
        record(s, "tools", "static", "static", 1, FULL_TOOLS, "ended")  # E3
        # week 2, static
        record(s, "art", "static", "static", 2, [("describeTour", M, 0.5)], "aborted")  # E4
        record(s, "death", "static", "static", 2, [
            ("describeTour", M, 0.5), ("gotoExhibit_1", M, 0.5), ("describeExhibit", L, 0.2),
            ("gotoExhibit_2", None, None),
        ], "stopped")  # E5
        # week 3, learning
        record(s, "art", "ucbvi", "learning", 3, [
            ("describeTour", M, 0.5), ("gotoExhibit_3", M, 0.6), ("describeExhibit", M, 0.6),
            ("describeMoreExhibit", H, 0.7), ("gotoExhibit_1", H, 0.8), ("describeExhibit", H, 0.9),
            ("endTour", H, 0.9),
        ], "ended")  # E6
        record(s, "art", "ucbvi", "learning", 3, [
            ("describeTour", H, 0.8), ("gotoExhibit_2", H, 0.7), ("describeExhibit", H, 0.8),
            ("describeMoreExhibit", M, 0.6), ("gotoExhibit_5", L, 0.3), ("describeExhibit", L, 0.2),
        ], "abandoned")  # E7
        # week 4, verification
        record(s, "tools", "static", "verification", 4, [
            ("describeTour", M, 0.4), ("gotoExhibit_1", L, 0.3),
        ], "abandoned")  # E8
        s.begin_episode("art", "static", 999.0, meta={"phase": "verification", "week": 4})  # running
        yield s


def test_excluded_episodes_are_counted(store):
    tours = load_tours(store)
    assert len(tours) == 7 and tours.aborted == 1 and tours.running == 1
    assert tours.aborted_by_phase == {"static": 1}


def test_phase_table_by_hand(store):
    table = phase_table(store)
    assert list(table) == ["static", "learning", "verification"]
    static = table["static"]
    assert (static.tours, static.aborted) == (4, 1)
    assert static.exhibits_mean == pytest.approx((2 + 0 + 5 + 1) / 4)
    assert static.completion_rate == pytest.approx(1 / 4)
    # per-action means: E1 3.2/7, E2 0.3/1, E3 8.6/12, E5 1.2/3 (its last action had no samples)
    assert static.engagement_mean == pytest.approx(13.3 / 23)
    assert static.ended_rate == pytest.approx(1 / 4)  # E3 ended after all five exhibits
    learning = table["learning"]
    # E6 reached endTour after two of art's five exhibits: it ended, but did not complete the tour
    assert (learning.tours, learning.exhibits_mean, learning.completion_rate, learning.ended_rate) == (2, 2.0, 0.0, 0.5)
    assert learning.engagement_mean == pytest.approx(8.4 / 13)
    verification = table["verification"]
    assert (verification.tours, verification.exhibits_mean, verification.completion_rate) == (1, 0.0, 0.0)
    assert verification.engagement_mean == pytest.approx(0.35)

    change = relative_change(table)
    assert change["exhibits"] == pytest.approx(0.0)
    assert change["completion"] == pytest.approx(-100.0)
    assert change["ended"] == pytest.approx(100.0)
    assert change["engagement"] == pytest.approx(100 * ((8.4 / 13) / (13.3 / 23) - 1))
    assert relative_change(table, "nope")["completion"] is None


def test_describe_more_share_by_hand(store):
    shares = describe_more_share(store)
    assert shares["static"] == {
        (1, L): Share(0, 1), (1, H): Share(1, 2),
        (2, L): Share(0, 1), (2, H): Share(0, 1),
        (3, H): Share(0, 1), (4, H): Share(0, 1), (5, H): Share(0, 1),
    }
    # E7 left during its second describeExhibit: no choice was made there, so it is not counted
    assert shares["learned"] == {(1, M): Share(1, 1), (1, H): Share(1, 1), (2, H): Share(0, 1)}
    assert shares["static"][(1, H)].share == pytest.approx(0.5)


def test_continuation_share_by_hand(store):
    cont = continuation_share(store)
    static = cont["static"]  # static and verification tours
    assert static[(0, M)] == Share(2, 3)  # E1, E5 went on; E8 left walking to its first exhibit
    assert static[(0, L)] == Share(0, 1) and static[(0, H)] == Share(1, 1)
    assert static[(1, H)] == Share(2, 2) and static[(1, L)] == Share(0, 1)
    assert static[(2, L)] == Share(0, 1) and static[(2, H)] == Share(1, 1)
    assert all(static[(k, H)] == Share(1, 1) for k in (3, 4, 5))
    learned = cont["learned"]
    assert learned == {
        (0, M): Share(1, 1), (0, H): Share(1, 1),
        (1, M): Share(1, 1), (1, H): Share(1, 1),
        (2, L): Share(0, 1), (2, H): Share(1, 1),  # E6 ended after two exhibits: it continued
    }
    by_phase = continuation_share(store, group=lambda t: t.phase)
    assert by_phase["verification"] == {(0, M): Share(0, 1)}


def test_exploration_by_hand(store):
    # distinct (state, action): E1 7, E2 0 (shares E1's first), E3 12, E5 4, E6 6, E7 5, E8 1
    ex = exploration(store, admissible_pairs=350)
    assert ex.visited == 35 and ex.share == pytest.approx(0.1)
    assert exploration(store, None).share is None
    assert explored_per_week(store) == [(1, 19, 19), (2, 4, 23), (3, 11, 34), (4, 1, 35)]
    with pytest.raises(ValueError):
        exploration(store, 0)


def test_weekly_series_by_hand(store):
    weeks = weekly_series(store)
    assert [w.week for w in weeks] == [1, 2, 3, 4]
    assert [w.phase for w in weeks] == ["static", "static", "learning", "verification"]
    w1 = weeks[0]
    assert w1.tours == 3 and w1.exhibits_mean == pytest.approx(7 / 3) and w1.completion_rate == pytest.approx(1 / 3)
    assert w1.engagement_mean == pytest.approx(12.1 / 20)
    # level changes: E1 (0,+1,0,-2,0,0), E3 alternating -1/+1 five times each then 0
    assert w1.engagement_change == pytest.approx(-1 / 17)
    assert (w1.change_up, w1.change_same, w1.change_down) == pytest.approx((6 / 17, 5 / 17, 6 / 17))
    assert (w1.new_pairs, w1.cumulative_pairs) == (19, 19)
    w2 = weeks[1]  # only E5: its last action had no samples, so one pair (M->M, M->L)
    assert w2.tours == 1 and w2.engagement_change == pytest.approx(-0.5)


def test_table_text(store):
    text = format_table(phase_table(store), exploration(store, 350))
    assert "static" in text and "learning" in text and "verification" in text
    assert "-100.0%" in text  # completion (every exhibit), learning against static
    assert "ended" in text
    assert "35 of 350" in text and "10.0%" in text


@pytest.fixture
def matplotlib():
    """The report extra's plotting library: tests that draw figures skip without it."""
    return pytest.importorskip("matplotlib", reason="figures need matplotlib (pip install 'pnpy[report]')")


def test_figures_are_written_and_open(store, tmp_path, matplotlib):
    from matplotlib.image import imread

    paths = write_figures(store, tmp_path / "figs", admissible_pairs=350)
    assert [p.name for p in paths] == ["weekly.png", "describe_more.png", "continuation.png", "exploration.png"]
    for p in paths:
        image = imread(p)
        assert image.ndim == 3 and image.shape[0] > 100 and image.shape[1] > 100


def test_weekly_figure_marks_the_weeks_the_visitors_changed(store, tmp_path, matplotlib):
    """A mark is a dashed line in the mark's colour across the panels: the plain figure has none
    of that colour, the marked one has it."""
    import numpy as np
    from matplotlib.image import imread

    plain = imread(write_figures(store, tmp_path / "plain")[0])
    marked = imread(write_figures(store, tmp_path / "marked", marks=[(2.5, "visitors change")])[0])
    def mark_pixels(image: np.ndarray) -> int:  # the mark's orange (#b35806), anti-aliased
        r, g, b = image[..., 0], image[..., 1], image[..., 2]
        return int(((r - b > 0.4) & (g - b > 0.2) & (r - g > 0.2)).sum())

    assert mark_pixels(plain) == 0
    assert mark_pixels(marked) > 200


def test_figures_without_learned_tours(tmp_path, matplotlib):
    with EpisodeStore(tmp_path / "static.db") as s:
        record(s, "tools", "static", "static", 5, FULL_TOOLS, "ended")
        paths = write_figures(s, tmp_path / "figs")
    assert all(p.stat().st_size > 0 for p in paths)


def test_empty_store_is_clear(tmp_path):
    with EpisodeStore(tmp_path / "empty.db") as s:
        assert phase_table(s) == {}
        assert format_table(phase_table(s)) == "no finished tours in the store"
        assert weekly_series(s) == [] and explored_per_week(s) == []
        assert describe_more_share(s) == {} and continuation_share(s) == {}
        with pytest.raises(ReportError, match="no finished tours"):
            write_figures(s, tmp_path / "figs")


def test_week_and_phase_fallbacks(tmp_path):
    with EpisodeStore(tmp_path / "plain.db") as s:
        ep = s.begin_episode("art", "ucbvi", 3 * 604800.0 + 5)
        s.record_step(
            ep, 0, "art|00000|doNothing|MEDIUM|none", "describeTour", "art|00000|describeTour|LOW|stopped", 0.1, "ucbvi", 1.0
        )
        s.end_episode(ep, "stopped", 10.0)
        (tour,) = load_tours(s)
    assert (tour.phase, tour.week, tour.condition) == ("ucbvi", 3, "learned")


def test_report_command(store, tmp_path, capsys, matplotlib):
    store.close()
    code = report_main([str(tmp_path / "study.db"), "--out", str(tmp_path / "cli"), "--admissible", "350"])
    out = capsys.readouterr().out
    assert code == 0 and "35 of 350" in out and "wrote" in out
    assert (tmp_path / "cli" / "weekly.png").is_file()
    assert report_main([str(tmp_path / "missing.db")]) == 1
    assert "no such episode store" in capsys.readouterr().err


def test_stops_fall_back_to_walks_when_describe_exhibit_is_not_learnable(tmp_path):
    with EpisodeStore(tmp_path / "walks.db") as s:
        record(s, "art", "static", "static", 1, [
            ("describeTour", M, 0.5), ("gotoExhibit_1", H, 0.8), ("describeMoreExhibit", H, 0.9),
            ("gotoExhibit_2", L, 0.2), ("endTour", L, 0.3),
        ], "ended")
        record(s, "art", "static", "static", 1, [("describeTour", M, 0.5), ("gotoExhibit_1", L, 0.2)], "abandoned")
        tours = load_tours(s)
    assert [t.exhibits_visited for t in tours] == [2, 1]
    # the second tour left during its first walk: no describe-more choice was made there
    assert describe_more_share(tours)["static"] == {(1, H): Share(1, 1), (2, L): Share(0, 1)}
    cont = continuation_share(tours)["static"]
    assert cont[(1, H)] == Share(1, 1) and cont[(1, L)] == Share(0, 1) and cont[(0, M)] == Share(2, 2)


def test_matplotlib_is_imported_only_to_draw():
    import subprocess
    import sys

    code = "import sys, pnpy.report; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
