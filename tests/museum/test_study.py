"""`pnpy study` end to end through the CLI, a small simulated deployment, and `pnpy report`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import run_cli


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Path:
    pytest.importorskip("matplotlib", reason="pnpy study draws its figures with matplotlib (pip install 'pnpy[report]')")
    out = tmp_path_factory.mktemp("study")
    res = run_cli(
        "study", "--static", "300", "--learning", "300", "--evaluation", "100", "--verification", "60", "--seed", "3",
        "--out", str(out), "--quiet", "--no-reference",
    )
    assert res.code == 0, res.err
    (out / "stdout.txt").write_text(res.out)
    return out


def test_summary_has_every_phase(study: Path) -> None:
    summary = json.loads((study / "summary.json").read_text())
    phases = summary["phases"]
    assert list(phases) == ["static", "learning", "evaluation", "verification"]
    assert [phases[p]["tours"] for p in phases] == [300, 300, 100, 60]
    for stats in phases.values():
        assert set(stats) >= {"tours", "exhibits_mean", "completion_rate", "ended_rate", "engagement_mean"}
        assert 0 <= stats["completion_rate"] <= stats["ended_rate"] <= 1 and 0 < stats["engagement_mean"] < 1
        assert 0 < stats["exhibits_mean"] <= 6
    share = summary["exploration"]["share"]
    assert 0 < share < 1


def test_the_learner_neither_idles_nor_ends_tours_early(study: Path) -> None:
    """The start of a tour is not the learner's (`learning: choices:`), and an early endTour
    can pay nothing (its return bound is 0), so optimism never tries it."""
    from pnpy.learning.store import EpisodeStore
    from pnpy.report.metrics import load_tours

    with EpisodeStore(study / "episodes.db", read_only=True) as store:
        learned = [t for t in load_tours(store) if t.phase in ("learning", "evaluation")]
    assert len(learned) == 400
    assert not any(s.action == "doNothing" for t in learned for s in t.steps)
    early = [t for t in learned if any(s.action == "endTour" for s in t.steps) and t.exhibits_visited < t.n_exhibits]
    assert not early


def test_evaluation_runs_the_learned_policy_without_learning(study: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    with EpisodeStore(study / "episodes.db", read_only=True) as store:
        phase = {e.id: e.meta["phase"] for e in store.episodes()}
        policies = {s.policy for s in store.steps() if phase[s.episode_id] == "evaluation"}
    assert policies == {"greedy"}


def test_the_store_holds_every_tour_and_its_steps(study: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    with EpisodeStore(study / "episodes.db", read_only=True) as store:
        episodes = list(store.episodes())
        assert len(episodes) == 760
        assert {e.outcome for e in episodes} <= {"ended", "stopped", "abandoned", "time-limit"}
        assert {e.meta["phase"] for e in episodes} == {"static", "learning", "evaluation", "verification"}
        steps = list(store.steps())
        assert {s.policy for s in steps} == {"static", "ucbvi", "greedy"}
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
    res = run_cli(
        "study", "--static", "1", "--learning", "0", "--verification", "0",
        "--out", str(tmp_path), "--visitor-model", "nowhere:Nobody", "--quiet",
    )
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


def test_the_reference_row_and_summary_entry() -> None:
    """What the study prints and stores of the best fixed policy, from a real (small) search."""
    from pnpy.museum.exhibits import Exhibit, ExhibitMap, Tour
    from pnpy.museum.reference import best_fixed
    from pnpy.museum.study import format_reference, reference_summary
    from pnpy.museum.visitor import DefaultVisitorModel

    exhibits = tuple(Exhibit(k, f"e{k}", (x, 0.0), 120, 100, 0.5) for k, x in enumerate((30.0, 2.0, 16.0), start=1))
    m = ExhibitMap({"zig": Tour("zig", "zig", 80, exhibits, (0.0, 0.0))}, robot_speed=0.4, speech_rate=2.3)
    ref = best_fixed(DefaultVisitorModel(appeal={"zig": (0.5,) * 3}), m, seed=1, first_tours=8, confirm_tours=200, workers=1)
    summary = reference_summary(ref)
    assert summary["policy"] == {"zig": ref.tours["zig"].best.label()}
    assert summary["exhibits_ci"][0] <= summary["exhibits_mean"] <= summary["exhibits_ci"][1]
    assert 0 <= summary["completion_rate"] <= summary["ended_rate"] <= 1
    row = format_reference(ref, {"exhibits_mean": ref.static.exhibits_mean})
    assert row.startswith("best fixed") and "per tour: zig " in row
    gain = 100 * (ref.pooled.exhibits_mean / ref.static.exhibits_mean - 1)
    assert f"{gain:+.1f}%" in row
