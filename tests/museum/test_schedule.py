"""Study schedules: the file format with its located errors, and `pnpy study --schedule` running
phases of changing visitors into one store and summary."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.museum.schedule import SchedulePhase, default_schedule, load_schedule
from tests.helpers import run_cli

GOOD = """\
phases:
  - {phase: static, tours: 40}
  - {phase: learning, tours: 30}
  - phase: learning
    name: learning-changed
    tours: 50
    visitor_model: pnpy.museum.drift:ChangedVisitorModel
  - {phase: evaluation, tours: 20}
"""


def _write(tmp_path: Path, text: str) -> Path:
    f = tmp_path / "schedule.yaml"
    f.write_text(text)
    return f


def test_a_schedule_reads_its_phases_in_order(tmp_path: Path) -> None:
    phases = load_schedule(_write(tmp_path, GOOD))
    assert [(p.kind, p.name, p.tours) for p in phases] == [
        ("static", "static", 40), ("learning", "learning", 30), ("learning", "learning-changed", 50),
        ("evaluation", "evaluation", 20),
    ]
    assert phases[2].visitor_model == "pnpy.museum.drift:ChangedVisitorModel" and phases[0].visitor_model is None
    assert [p.name for p in default_schedule(1, 2, 3, 4)] == ["static", "learning", "evaluation", "verification"]


@pytest.mark.parametrize(
    ("text", "where", "message"),
    [
        ("phases:\n  - {phase: static, tours: 4}\n  - {phase: lerning, tours: 3}\n", ":3:", "unknown phase 'lerning'"),
        ("phases:\n  - {phase: static, tours: -4}\n", ":2:", "whole number"),
        ("phases:\n  - {phase: static, tours: 4, colour: red}\n", ":2:", "unknown key 'colour'"),
        ("phases:\n  - {phase: static}\n", ":2:", "needs `tours:`"),
        ("phases:\n  - {phase: static, tours: 4}\n  - {phase: learning, tours: 4, name: static}\n", ":3:", "cannot be called"),
        ("phases:\n  - {phase: static, tours: 4, name: a}\n  - {phase: learning, tours: 4, name: a}\n", ":3:",
         "already a static phase"),
        ("phases: []\n", ":1:", "at least one"),
        ("phase:\n  - {phase: static, tours: 4}\n", ":1:", "list of `phases:`"),
        ("phases:\n  - {phase: static, tours: 4, visitor_model: nothing}\n", ":2:", "module:Class"),
    ],
)
def test_a_wrong_schedule_is_one_located_error(tmp_path: Path, text: str, where: str, message: str) -> None:
    with pytest.raises(PlanError) as err:
        load_schedule(_write(tmp_path, text))
    shown = str(err.value)
    assert "schedule.yaml" + where in shown and message in shown, shown


def test_schedule_phase_checks_its_fields() -> None:
    with pytest.raises(ValueError, match="phase must be"):
        SchedulePhase("warmup", 3)
    with pytest.raises(ValueError, match="tours"):
        SchedulePhase("static", -1)


def test_cli_refuses_a_schedule_with_a_model_that_does_not_load_before_any_tour(tmp_path: Path) -> None:
    f = _write(
        tmp_path, "phases:\n  - {phase: static, tours: 4}\n  - {phase: learning, tours: 4, visitor_model: 'no_such_mod:X'}\n"
    )
    res = run_cli("study", "--schedule", str(f), "--out", str(tmp_path / "out"), "--quiet", "--no-reference")
    assert res.code != 0 and "Traceback" not in res.err
    assert "schedule.yaml:3:" in res.err and "no_such_mod" in res.err
    assert not (tmp_path / "out" / "episodes.db").exists()


def test_a_study_runs_its_schedule_with_each_phase_s_visitors(tmp_path: Path) -> None:
    """Phases keep their names in the table and summary.json; the learner warm-starts once and
    learns on through the second learning phase."""
    pytest.importorskip("matplotlib", reason="pnpy study draws its figures with matplotlib (pip install 'pnpy[report]')")
    out = tmp_path / "out"
    res = run_cli("study", "--schedule", str(_write(tmp_path, GOOD)), "--out", str(out), "--quiet", "--no-reference",
                  "--memory", "200", "--seed", "4")
    assert res.code == 0, res.err
    summary = json.loads((out / "summary.json").read_text())
    assert {k: v["tours"] for k, v in summary["phases"].items()} == {
        "static": 40, "learning": 30, "learning-changed": 50, "evaluation": 20,
    }
    assert "learning-changed_vs_static_percent" in summary
    assert [p["name"] for p in summary["schedule"]] == ["static", "learning", "learning-changed", "evaluation"]
    assert summary["config"]["memory"] == 200
    assert res.out.count("warm-started") == 1 and "counts halving every 200 tours" in res.out
    assert "learning-changed" in res.out
    assert (out / "weekly.png").stat().st_size > 0
