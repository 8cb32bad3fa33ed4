"""The last corners of upstream PNP: PNPgen's numbered names in PNML, an interrupt against the
action's own end in one step, and actions still running when the plan reaches its goal."""

from __future__ import annotations

from pathlib import Path

from pnpy.formats.pnml import read_pnml
from pnpy.tools.dryrun import dry_run
from tests.helpers import run_cli


def pnml(places: list[tuple[str, str, int]], transitions: list[tuple[str, str]], arcs: list[tuple[str, str]]) -> str:
    body = "".join(
        f'<place id="{pid}"><name><value>{label}</value></name><initialMarking><value>{m}</value></initialMarking></place>'
        for pid, label, m in places
    )
    body += "".join(f'<transition id="{tid}"><name><value>{label}</value></name></transition>' for tid, label in transitions)
    body += "".join(f'<arc id="a{i}" source="{s}" target="{t}"/>' for i, (s, t) in enumerate(arcs))
    return f'<?xml version="1.0"?>\n<pnml><net id="n">{body}</net></pnml>\n'


def events(record) -> dict[int, list[str]]:
    out: dict[int, list[str]] = {}
    for step, kind, action in record.events:
        out.setdefault(step, []).append(f"{kind} {action}")
    return {k: sorted(v) for k, v in out.items()}


# -- item: PNPgen names timed actions by a number ------------------------------------------------

NUMBERED = pnml(
    [("p0", "init", 1), ("p1", "5.exec", 0), ("p2", "goal", 0)],
    [("t1", "5.start"), ("t2", "[5.finished] 5.end")],
    [("p0", "t1"), ("t1", "p1"), ("p1", "t2"), ("t2", "p2")],
)


def test_pnml_accepts_numbered_action_names(tmp_path: Path) -> None:
    path = tmp_path / "timed.pnml"
    path.write_text(NUMBERED)
    assert run_cli("validate", "-q", str(path)).code == 0
    record = dry_run(read_pnml(NUMBERED.encode(), "timed.pnml"), 10)
    assert events(record) == {1: ["start 5"], 3: ["end 5"]} and record.result == "goal"


def test_pnml_names_without_operators_only(tmp_path: Path) -> None:
    path = tmp_path / "bad.pnml"
    path.write_text(NUMBERED.replace("[5.finished]", "[5.finished&amp;x]"))
    res = run_cli("validate", str(path))
    assert res.code == 1 and "single '&' is not an operator" in res.out


def test_yaml_keeps_its_stricter_names(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    path.write_text("plan: p\nsteps:\n  - wait: 5.finished\n    timeout: 3\n")
    res = run_cli("validate", str(path))
    assert res.code == 1 and "an atom must start with a letter" in res.out


# -- item: an interrupt and the action's own end in the same step ----------------------------------

# PNPgen's timed action: `a` and its timer `t` run together; whichever ends first interrupts the
# other. With t ending at step 3 and a finishing at step 4, step 4 has both `a.end` and the
# timer's `a.interrupt []` fireable on a's token.
TIMED = pnml(
    [("p0", "init", 1), ("pa", "a.exec", 0), ("pt", "t.exec", 0), ("x6", "X6", 0), ("x11", "X11", 0), ("g", "goal", 0)],
    [("t0", "a.start t.start"), ("t1", "a.end"), ("t2", "t.end"), ("t3", "t.interrupt []"), ("t4", "a.interrupt []")],
    [("p0", "t0"), ("t0", "pa"), ("t0", "pt"), ("pa", "t1"), ("t1", "x6"), ("pt", "t2"), ("t2", "x11"),
     ("pt", "t3"), ("x6", "t3"), ("t3", "g"), ("pa", "t4"), ("x11", "t4"), ("t4", "g")],
)


def test_strict_fires_the_interrupt_first() -> None:
    plan = read_pnml(TIMED.encode(), "timed.pnml")
    record = dry_run(plan, 10, {"a": 3, "t": 2}, strict=True)
    assert events(record) == {1: ["start a", "start t"], 3: ["end t"], 4: ["interrupt a"]}
    assert (record.result, record.last_step) == ("goal", 4)


def test_default_ends_the_action_that_finished() -> None:
    plan = read_pnml(TIMED.encode(), "timed.pnml")
    record = dry_run(plan, 10, {"a": 3, "t": 2})
    assert events(record)[4] == ["end a"]
    assert record.result == "running"  # the net then waits: X6 and X11 never meet


# -- item: actions still running at the goal --------------------------------------------------------

BRANCHES = pnml(
    [("p0", "init", 1), ("pa", "a.exec", 0), ("pb", "b.exec", 0), ("g", "goal", 0)],
    [("t0", "a.start b.start"), ("t1", "a.end")],
    [("p0", "t0"), ("t0", "pa"), ("t0", "pb"), ("pa", "t1"), ("t1", "g")],
)


def test_default_interrupts_what_still_runs_at_the_goal() -> None:
    record = dry_run(read_pnml(BRANCHES.encode(), "b.pnml"), 10, {"b": 9})
    assert events(record) == {1: ["start a", "start b"], 3: ["end a", "interrupt b"]}
    assert record.result == "goal"


def test_strict_reports_nothing_for_it(tmp_path: Path) -> None:
    record = dry_run(read_pnml(BRANCHES.encode(), "b.pnml"), 10, {"b": 9}, strict=True)
    assert events(record) == {1: ["start a", "start b"], 3: ["end a"]}
    path = tmp_path / "branches.pnml"  # not b.pnml: that would make action b a sub-plan
    path.write_text(BRANCHES)
    res = run_cli("dry-run", str(path), "--duration", "b=9", "--strict", "--trace", "jsonl")
    lines = res.out.splitlines()
    assert [line for line in lines if '"action": "b"' in line] == ['{"step": 1, "event": "start", "action": "b"}']
    assert lines[-1] == '{"step": 3, "result": "goal"}'
