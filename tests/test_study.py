"""`pnpy study` end to end through the CLI, a small simulated deployment, and `pnpy report`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import run_cli


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("study")
    res = run_cli("study", "--static", "300", "--learning", "300", "--verification", "60", "--seed", "3", "--out", str(out), "--quiet")
    assert res.code == 0, res.err
    (out / "stdout.txt").write_text(res.out)
    return out


def test_summary_has_every_phase(study: Path) -> None:
    summary = json.loads((study / "summary.json").read_text())
    phases = summary["phases"]
    assert set(phases) == {"static", "learning", "verification"}
    assert [phases[p]["tours"] for p in ("static", "learning", "verification")] == [300, 300, 60]
    for stats in phases.values():
        assert set(stats) >= {"tours", "exhibits_mean", "completion_rate", "engagement_mean"}
        assert 0 <= stats["completion_rate"] <= 1 and 0 < stats["engagement_mean"] < 1
        assert 0 < stats["exhibits_mean"] <= 6
    share = summary["exploration"]["share"]
    assert 0 < share < 1


def test_learning_is_not_worse_than_static_on_the_default_model(study: Path) -> None:
    """The learner's objective is engagement over the tour; the paper's headline metric is
    completion. On the default visitor model the learning phase completes at least as many
    tours as the static one (docs/museum.md reports what it gives on the other metrics)."""
    phases = json.loads((study / "summary.json").read_text())["phases"]
    assert phases["learning"]["completion_rate"] >= phases["static"]["completion_rate"]


def test_the_store_holds_every_tour_and_its_steps(study: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    with EpisodeStore(study / "episodes.db", read_only=True) as store:
        episodes = list(store.episodes())
        assert len(episodes) == 660
        assert {e.outcome for e in episodes} <= {"ended", "stopped", "abandoned", "time-limit"}
        assert {e.meta["phase"] for e in episodes} == {"static", "learning", "verification"}
        steps = list(store.steps())
        assert {s.policy for s in steps} == {"static", "ucbvi"}
        assert any(r.level for r in store.action_engagement())


def test_figures_are_images_that_open(study: Path) -> None:
    import matplotlib.image as mpimg

    names = sorted(p.name for p in study.glob("*.png"))
    assert names == ["continuation.png", "describe_more.png", "exploration.png", "weekly.png"]
    for name in names:
        img = mpimg.imread(study / name)
        assert img.shape[0] > 100 and img.shape[1] > 100


def test_table_is_printed(study: Path) -> None:
    out = (study / "stdout.txt").read_text()
    assert "change against static" in out and "explored state-action pairs" in out


def test_report_from_the_store(study: Path, tmp_path: Path) -> None:
    res = run_cli("report", str(study / "episodes.db"), "--out", str(tmp_path))
    assert res.code == 0, res.err
    assert "static" in res.out and "learning" in res.out
    assert len(list(tmp_path.glob("*.png"))) == 4


def test_bad_visitor_model_is_one_line(tmp_path: Path) -> None:
    res = run_cli("study", "--static", "1", "--learning", "0", "--verification", "0", "--out", str(tmp_path), "--visitor-model", "nowhere:Nobody", "--quiet")
    assert res.code == 1
    assert res.err.count("\n") == 1 and "nowhere" in res.err


def test_steps_are_stamped_with_the_simulated_clock(study: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    with EpisodeStore(study / "episodes.db", read_only=True) as store:
        first = next(iter(store.episodes()))
        times = [s.t for s in store.steps(first.id)]
        assert times == sorted(times) and times[0] >= first.started_at
        assert len(set(times)) == len(times)  # each action starts at its own time
        assert times[-1] <= first.ended_at
