"""`pnpy run --policy` and settings files: the choice policy is chosen outside the plan."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers import FIXTURES, run_cli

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


def test_settings_memory_gives_the_learner_counts_that_forget(tmp_path: Path) -> None:
    import math

    from pnpy.settings import load_settings

    settings = tmp_path / "pnpy.yaml"
    settings.write_text("policy: ucbvi\nmemory: 1500\n")
    assert load_settings(settings).learner().memory == 1500.0
    assert math.isinf(load_settings(None).learner().memory)


def test_bad_settings_file_is_located(tmp_path: Path) -> None:
    settings = tmp_path / "pnpy.yaml"
    settings.write_text("policy: random\nsigmaa: 3\n")
    res = run("--settings", str(settings))
    assert res.code == 1
    assert f"{settings}:2:1: unknown setting 'sigmaa'" in res.err


@pytest.mark.parametrize(
    "text,where,message",
    [
        ("policy: !!python/object/apply:os.system [echo hi]\n", "1:9", "YAML tag"),
        ("policy: random\nsigma: [1, 2]\n", "2:1", "setting 'sigma' has the wrong type: [1, 2]"),
        ("policy: random\npolicy: greedy\n", "2:1", "duplicate key 'policy'"),
        ("- policy\n", "1:1", "a settings file is a mapping of settings"),
        ("policy: random\nmemory: 0\n", "2:1", "memory is a number of tours > 0"),
    ],
)
def test_settings_files_are_read_as_safely_as_plans(tmp_path: Path, text: str, where: str, message: str) -> None:
    """The one located-YAML reader: no tags (nothing constructed), typed values, duplicate keys
    refused, each error at its line and column, exit 1, no traceback."""
    settings = tmp_path / "pnpy.yaml"
    settings.write_text(text)
    res = run("--settings", str(settings))
    assert res.code == 1
    assert f"{settings}:{where}: " in res.err and message in res.err
    assert "Traceback" not in res.err


PICK = """\
plan: pick
conditions: [wantsB]
steps:
  - choice: c
    default: {if: wantsB, then: b}
    options: [a, b]
  - goal
"""

PICK_BINDINGS = """\
actions_dir: {actions}
conditions:
  closed_world: true
  fluents: {{wantsB: {wants}}}
actions:
  a: {{impl: demo.wait, params: {{seconds: 1}}}}
  b: {{impl: demo.wait, params: {{seconds: 1}}}}
"""


def _started(log: Path) -> list[str]:
    from pnpy.runtime.monitors import read_jsonl

    return [e["action"] for e in read_jsonl(log) if e["event"] == "action_started"]


def test_one_static_policy_in_run_with_and_without_a_store_and_in_dry_run(tmp_path: Path) -> None:
    """A conditional default decides the same way whatever the entry point."""
    from tests.helpers import ROOT

    plan = tmp_path / "plan.yaml"
    plan.write_text(PICK)
    for wants, expected in (("true", "b"), ("false", "a")):
        bindings = tmp_path / f"pick_{wants}.bindings.yaml"
        bindings.write_text(PICK_BINDINGS.format(actions=ROOT / "actions", wants=wants))
        for extra in ((), ("--store", str(tmp_path / f"{wants}.db"))):
            log = tmp_path / f"{wants}{len(extra)}.jsonl"
            res = run_cli("run", str(plan), "--actions", str(bindings), "--virtual-clock", "-q", "--log", str(log), *extra)
            assert res.code == 0, res.err
            assert _started(log) == [expected], (wants, extra)
        cond = ["--condition", "wantsB=0-20"] if wants == "true" else []
        res = run_cli("dry-run", str(plan), "--steps", "20", *cond)
        assert res.code == 0, res.err
        assert f"start {expected}" in res.out and f"start {'a' if expected == 'b' else 'b'}" not in res.out


VOICE = """\
plan: voice
steps:
  - choice: how
    options:
      - {option: loud, do: [report]}
      - {option: quiet, do: [report]}
  - goal
"""


def test_options_named_apart_from_their_actions_are_the_learnable_actions(tmp_path: Path) -> None:
    """Each option is an MDP step of its own when it starts no action of its name."""
    from pnpy.learning.store import EpisodeStore
    from tests.helpers import ROOT

    plan = tmp_path / "voice.yaml"
    plan.write_text(VOICE)
    bindings = tmp_path / "voice.bindings.yaml"
    bindings.write_text(f"actions_dir: {ROOT / 'actions'}\nactions:\n  report: {{impl: demo.wait, params: {{seconds: 1}}}}\n")
    db = tmp_path / "voice.db"
    for policy in ("static", "random", "ucbvi", "greedy"):
        res = run_cli(
            "run", str(plan), "--actions", str(bindings), "--virtual-clock", "-q", "--store", str(db), "--policy", policy
        )
        assert res.code == 0, res.err
    with EpisodeStore(db, read_only=True) as store:
        steps = list(store.steps())
    assert [s.policy for s in steps] == ["static", "random", "ucbvi", "greedy"]
    assert {s.action for s in steps} <= {"loud", "quiet"} and steps[0].action == "loud"
    res = run_cli("learn", "space", str(plan))
    assert res.code == 0 and "0=loud, 1=quiet" in res.out


def test_a_learning_set_up_that_cannot_be_built_is_a_located_validate_error(tmp_path: Path) -> None:
    plan = tmp_path / "ghost.yaml"
    plan.write_text(VOICE.replace("plan: voice\n", "plan: ghost\nlearning:\n  actions: [ghost]\n"))
    res = run_cli("validate", str(plan))
    assert res.code == 1
    assert res.out.strip().startswith(f"{plan}:5:5: error: the learning layer cannot use this plan's choice points")
