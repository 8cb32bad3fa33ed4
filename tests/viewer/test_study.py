"""The study's watch and feed without a browser: the weekly figures agree with the report's, the
choices carry UCBVI's values, and watching changes nothing in the study's results."""

from __future__ import annotations

from pathlib import Path

from pnpy.learning.store import EpisodeStore
from pnpy.museum.study import StudyConfig, run_study
from pnpy.report.metrics import phase_table, weekly_series
from pnpy.viewer.study import StudyFeed, StudyWatch


def small(out: Path, static: int = 60, learning: int = 60) -> StudyConfig:
    return StudyConfig(out=out, static=static, learning=learning, evaluation=0, verification=0, figures=False,
                       progress=False, reference=False)


def test_the_feed_follows_a_study_and_its_figures_are_the_reports(tmp_path: Path) -> None:
    watch = StudyWatch()
    feed = StudyFeed(watch)
    result = run_study(small(tmp_path / "watched", 200, 120), echo=lambda _: None, watch=watch)
    frame = feed.poll()
    study = frame["study"]
    assert study["ended"] and study["tours"] == study["total"] == 320
    assert study["phase"] == "learning" and study["policy"] == "ucbvi"
    assert study["explored"] == result.summary["exploration"]["visited_pairs"]
    assert study["admissible"] == result.summary["exploration"]["admissible_pairs"]
    with EpisodeStore(result.store, read_only=True) as store:
        weeks = weekly_series(store)
        phases = phase_table(store)
    assert [(w["week"], w["phase"], w["tours"]) for w in study["weeks"]] == [(w.week, w.phase, w.tours) for w in weeks]
    for mine, theirs in zip(study["weeks"], weeks, strict=True):
        assert abs(mine["exhibits_mean"] - theirs.exhibits_mean) < 1e-9
        assert abs(mine["completion_rate"] - theirs.completion_rate) < 1e-9
    for name, stats in phases.items():
        assert abs(study["phases"][name]["completion_rate"] - stats.completion_rate) < 1e-9
    assert frame["plan"] in watch.plans and frame["marking"]  # the last tour, drawn
    assert frame["unseen_runs"] == 319  # one poll: every tour but the last went by unseen
    # the engagement signal: the last window of simulated time, up to the frame's clock or, when the
    # last sample is older (the tour ended between two polls of its monitor), up to that sample
    samples = frame["samples"]
    end = samples[-1][0] if samples else None
    assert end is not None and end <= frame["t"] and frame["t"] - end < 60
    assert all(end - feed.window <= t <= end for t, _ in samples) and samples[0][0] < end - feed.window + 5
    choices = frame["choices"]
    assert choices and all(c["policy"] == "ucbvi" for c in choices)
    for c in choices:
        assert c["taken"] in [o["action"] for o in c["options"]]
        assert all(o["q"] is not None and o["count"] is not None for o in c["options"])


def test_watching_changes_nothing_in_the_results(tmp_path: Path) -> None:
    bare = run_study(small(tmp_path / "bare"), echo=lambda _: None)
    watched = run_study(small(tmp_path / "watched"), echo=lambda _: None, watch=StudyWatch())
    assert bare.summary["phases"] == watched.summary["phases"]
    assert bare.summary["exploration"] == watched.summary["exploration"]


def test_static_choices_list_the_options_without_values(tmp_path: Path) -> None:
    watch = StudyWatch()
    run_study(small(tmp_path / "static", 30, 0), echo=lambda _: None, watch=watch)
    choices = list(watch.sink.choices)
    assert choices and all(c.policy == "static" and c.state is None for c in choices)
    assert all(o.q is None and o.bonus is None and o.count is None for c in choices for o in c.options)


def test_the_signal_window_ends_at_the_latest_sample_when_the_clock_is_ahead_of_it() -> None:
    """The simulated tours' monitor polls at action starts and ends, so the clock may run ahead
    of the samples polled so far: the window is the last `window` seconds of signal."""
    from pnpy.engagement.base import EngagementSample

    watch = StudyWatch()
    feed = StudyFeed(watch, window=10.0)
    watch.samples.extend(EngagementSample(float(t), 0.5) for t in range(100))
    assert [t for t, _ in feed._signal(50.0)] == [float(t) for t in range(40, 51)]  # the clock's window
    assert [t for t, _ in feed._signal(500.0)] == [float(t) for t in range(89, 100)]  # up to the latest sample
    assert feed._signal(None) == []
