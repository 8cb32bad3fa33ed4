"""An action failure that nothing handles ends the plan with outcome `failed` (dry-run, the
executor, `pnpy run`), unless the plan says `unhandled_failure: wait`."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pnpy.core.clock import VirtualClock
from pnpy.core.executor import failure_handled_places
from pnpy.formats.loader import load_plan
from pnpy.runtime.actions import Action, Bindings
from pnpy.runtime.runner import run_plan
from pnpy.tools.dryrun import dry_run
from tests.helpers import FIXTURES, run_cli

SEQUENCE = "plan: f\nsteps:\n  - goto\n  - say\n"


def plan_file(tmp_path: Path, text: str, name: str = "f.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


class Refuses(Action):
    def on_step(self) -> None:
        self.fail("battery low")


class Quick(Action):
    def on_step(self) -> None:
        self.succeed()


# -- the executor and dry runs ----------------------------------------------------------------------


def test_unhandled_failure_ends_the_plan(tmp_path: Path) -> None:
    plan = load_plan(plan_file(tmp_path, SEQUENCE))
    record = dry_run(plan, 50, failures={"goto": 3})
    assert (record.result, record.outcome, record.last_step) == ("fail", "failed", 4)
    assert record.failure == ("goto", "scripted")
    assert record.events == [(1, "start", "goto"), (4, "fail", "goto")]


def test_dry_run_cli_says_which_action_failed(tmp_path: Path) -> None:
    path = plan_file(tmp_path, SEQUENCE)
    res = run_cli("dry-run", str(path), "--fail", "goto=3")
    assert res.code == 0
    assert res.out.strip().splitlines()[-1] == "fail at step 4 (outcome failed): goto failed (scripted) and nothing handles it"
    res = run_cli("dry-run", str(path), "--fail", "goto=3", "--trace", "jsonl")
    last = json.loads(res.out.splitlines()[-1])
    assert last == {"step": 4, "result": "fail", "outcome": "failed", "action": "goto", "reason": "scripted"}


def test_the_plan_may_wait(tmp_path: Path) -> None:
    plan = load_plan(plan_file(tmp_path, SEQUENCE + "unhandled_failure: wait\n"))
    record = dry_run(plan, 20, failures={"goto": 3})
    assert (record.result, record.last_step) == ("running", 20)


def test_bad_unhandled_failure_value(tmp_path: Path) -> None:
    path = plan_file(tmp_path, SEQUENCE + "unhandled_failure: maybe\n")
    res = run_cli("validate", str(path))
    assert res.code == 1 and f"{path}:5:20: error: `unhandled_failure:` is fail or wait, not 'maybe'" in res.out


@pytest.mark.parametrize(
    "text",
    [
        "plan: f\nsteps:\n  - action: goto\n    on_fail: [say]\n",
        "plan: f\nsteps: [goto, say]\nrules:\n  - on_failure: goto\n    do: [say, skip_action]\n",
    ],
    ids=["on_fail", "failure-rule"],
)
def test_handled_failures_go_on(tmp_path: Path, text: str) -> None:
    plan = load_plan(plan_file(tmp_path, text))
    assert failure_handled_places(plan) == {plan.place_named("goto.exec").index}
    record = dry_run(plan, 50, failures={"goto": 3})
    assert record.result == "goal" and record.failure is None
    assert (4, "fail", "goto") in record.events and any(e[1:] == ("start", "say") for e in record.events)


def test_pnml_fail_transition_handles_it() -> None:
    plan = load_plan(FIXTURES / "run" / "one_action.pnml")
    record = dry_run(plan, 10, failures={"act": 1})
    assert (record.result, record.outcome, record.failure) == ("fail", "fail", None)


def test_parallel_branch_is_interrupted_when_the_plan_fails(tmp_path: Path) -> None:
    text = "plan: f\nsteps:\n  - parallel:\n      - [goto]\n      - [look]\n"
    record = dry_run(load_plan(plan_file(tmp_path, text)), 50, {"look": 10}, failures={"goto": 2})
    assert record.outcome == "failed"
    assert (4, "fail", "goto") in record.events and (4, "interrupt", "look") in record.events


# -- pnpy run -----------------------------------------------------------------------------------------


def test_run_plan_ends_with_the_failed_action(tmp_path: Path) -> None:
    plan = load_plan(plan_file(tmp_path, SEQUENCE))
    result = run_plan(plan, Bindings.of({"goto": Refuses, "say": Quick}), VirtualClock(dt=0.1), max_seconds=60)
    assert (result.result, result.outcome, result.stopped) == ("fail", "failed", None)
    assert result.failure == ("goto", "battery low") and result.steps == 2


def test_cli_run_exits_3_and_names_the_action(tmp_path: Path, capsys) -> None:
    from pnpy.cli import main

    (tmp_path / "actions").mkdir()
    (tmp_path / "actions" / "faults.py").write_text(
        "from pnpy.runtime.actions import Action\n\n"
        "class Refuses(Action):\n    def on_step(self):\n        self.fail('battery low')\n"
    )
    b = tmp_path / "b.yaml"
    b.write_text("actions:\n  goto: faults.refuses\n  say: faults.refuses\n")
    rc = main(["run", str(plan_file(tmp_path, SEQUENCE)), "--actions", str(b), "--virtual-clock", "-q"])
    assert rc == 3
    assert capsys.readouterr().out.strip() == (
        "plan failed: outcome failed: goto failed (battery low) and the plan does not handle it (step 2, 0.10 s)"
    )
