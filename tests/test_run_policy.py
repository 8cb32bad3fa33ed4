"""`pnpy run --policy` and settings files: the choice policy is chosen outside the plan."""

from __future__ import annotations

from pathlib import Path

from conftest import FIXTURES, run_cli

RUN = FIXTURES / "run"


def run(*extra: str):
    return run_cli("run", str(RUN / "choose.yaml"), "--actions", str(RUN / "tour_bindings.yaml"), "--virtual-clock", "-q", *extra)


def test_policies_are_recorded_per_step(tmp_path: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    db = tmp_path / "runs.db"
    for policy in ("static", "random", "random", "ucbvi", "greedy"):
        res = run("--policy", policy, "--store", str(db))
        assert res.code == 0, res.err
    with EpisodeStore(db, read_only=True) as store:
        steps = list(store.steps())
        assert [s.policy for s in steps] == ["static", "random", "random", "ucbvi", "greedy"]
        assert {s.action for s in steps} <= {"say_hello", "say_goodbye"}
        assert steps[0].action == "say_hello"  # the static default


def test_learned_policies_need_a_store() -> None:
    res = run("--policy", "ucbvi")
    assert res.code == 2 and "needs --store" in res.err


def test_settings_file_chooses_the_policy(tmp_path: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    settings = tmp_path / "pnpy.yaml"
    settings.write_text("policy: random\nseed: 4\n")
    db = tmp_path / "runs.db"
    assert run("--settings", str(settings), "--store", str(db)).code == 0
    with EpisodeStore(db, read_only=True) as store:
        assert [s.policy for s in store.steps()] == ["random"]


def test_bad_settings_file_is_located(tmp_path: Path) -> None:
    settings = tmp_path / "pnpy.yaml"
    settings.write_text("policy: random\nsigmaa: 3\n")
    res = run("--settings", str(settings))
    assert res.code == 1
    assert f"{settings}:2:1: unknown setting 'sigmaa'" in res.err
