"""PNPgen text plans: syntax, the nets they compile to, errors, and step-for-step agreement
with the nets PNPgen generated (the corpus in ../shared/pnp, skipped when absent)."""

from __future__ import annotations

import random
import shutil
from pathlib import Path

import pytest

from pnpy.core.diagnostics import PlanError
from pnpy.core.plan import Plan
from pnpy.exec_rules import apply_rules, parse_rules_file
from pnpy.formats.loader import load_plan
from pnpy.formats.textplan import read_text_plan
from pnpy.tools.dryrun import dry_run
from tests.helpers import SHARED_PNP

PNPGEN = SHARED_PNP / "pnpgen"


def text_plan(text: str, source: str = "t.plan", **kw: object) -> Plan:
    return read_text_plan(text.encode(), source, sidecar=False, **kw)  # type: ignore[arg-type]


def arcs(plan: Plan) -> list[tuple[str, list[str], list[str]]]:
    net = plan.net
    return [
        (
            t.name,
            sorted(plan.places[p].name for p, _ in net.inputs(t.index)),
            sorted(plan.places[p].name for p, _ in net.outputs(t.index)),
        )
        for t in plan.transitions
    ]


def events(plan: Plan, steps: int = 40, durations: dict | None = None, conditions: dict | None = None) -> dict:
    return dry_run(plan, steps, durations or {}, conditions or {}).normal_form()


# -- the nets text plans compile to ---------------------------------------------------------


def test_sequence() -> None:
    plan = text_plan("goto_a; say_b")
    assert plan.name == "t"
    assert arcs(plan) == [
        ("goto_a.start", ["init"], ["goto_a.exec"]),
        ("goto_a.end", ["goto_a.exec"], ["X4"]),
        ("say_b.start", ["X4"], ["say_b.exec"]),
        ("say_b.end", ["say_b.exec"], ["goal"]),
    ]
    assert plan.net.initial[plan.place_named("init").index] == 1
    assert events(plan) == {
        "events": {"1": [["start", "goto_a"]], "3": [["end", "goto_a"]], "4": [["start", "say_b"]], "6": [["end", "say_b"]]},
        "result": "goal",
    }


def test_timed_action_structure() -> None:
    plan = text_plan("a|30")
    assert arcs(plan) == [
        ("[]", ["init"], ["X2", "X7"]),
        ("a.start", ["X2"], ["a.exec"]),
        ("a.end", ["a.exec"], ["X6"]),
        ("wait_30.start", ["X7"], ["wait_30.exec"]),
        ("wait_30.end", ["wait_30.exec"], ["X11"]),
        ("wait_30.interrupt []", ["X6", "wait_30.exec"], ["goal"]),
        ("a.interrupt []", ["X11", "a.exec"], ["goal"]),
    ]
    # the action ends first: the timer is interrupted; the timer ends first: the action is
    assert events(plan, durations={"a": 2, "wait_30": 5})["events"]["5"] == [["interrupt", "wait_30"]]
    assert events(plan, durations={"a": 9, "wait_30": 3})["events"]["6"] == [["interrupt", "a"]]


def test_parallel_and_grouping() -> None:
    plan = text_plan("a; { b; c } || d || { e }; f")
    fork = [t for t in arcs(plan) if t[0] == "[]" and t[1] == ["X4"]]
    assert len(fork) == 1 and len(fork[0][2]) == 3
    join = [t for t in arcs(plan) if t[0] == "[]" and len(t[1]) == 3]
    assert len(join) == 1
    ev = events(plan)
    assert ev["result"] == "goal"
    assert ev["events"]["5"] == [["start", "b"], ["start", "d"], ["start", "e"]]
    assert ev["events"]["8"] == [["start", "c"]] and ev["events"]["12"] == [["start", "f"]]


def test_conditional_nested() -> None:
    plan = text_plan("a; < c ? b; < d ? e : (not d) ? f > : (not c) ? g >; h")
    guards = [t.name for t in plan.transitions if t.name.startswith("[")]
    assert guards == ["[c]", "[(not c)]", "[d]", "[(not d)]"]
    ev = events(plan, conditions={"c": [(1, 99)]})
    assert [e for step in ev["events"].values() for e in step if e[0] == "start"] == [
        ["start", "a"], ["start", "b"], ["start", "f"], ["start", "h"]
    ]
    ev = events(plan, conditions={"d": [(1, 99)]})
    assert ["start", "g"] in ev["events"]["5"] and ev["result"] == "goal"


def test_conditional_first_branch_wins_when_both_hold() -> None:
    plan = text_plan("< x ? a : y ? b >")
    assert events(plan, conditions={"x": [(1, 9)], "y": [(1, 9)]})["events"]["2"] == [["start", "a"]]


def test_labels_and_gotos() -> None:
    plan = text_plan("LABEL_top; a; < done ? b : (not done) ? GOTO_top >")
    assert plan.place_named("init LABEL_top").label.names == ("init", "LABEL_top")
    ev = events(plan, 20, conditions={"done": [(9, 99)]})
    starts = [(int(k), e[1]) for k, v in ev["events"].items() for e in v if e[0] == "start"]
    assert starts == [(1, "a"), (6, "a"), (10, "b")] and ev["result"] == "goal"


def test_forward_goto_and_label_after_goto() -> None:
    plan = text_plan("a; GOTO_end; LABEL_skipped; b; LABEL_end; c")
    ev = events(plan)
    assert [e[1] for v in ev["events"].values() for e in v if e[0] == "start"] == ["a", "c"]
    assert ev["result"] == "goal"
    assert plan.place_named("LABEL_end").label.names == ("LABEL_end",)


def test_label_on_the_last_place_is_also_the_goal() -> None:
    plan = text_plan("LABEL_again; a; < c ? GOTO_again : (not c) ? b >; LABEL_done")
    (goal,) = [p for p in plan.places if p.label.goal]
    assert goal.name == "LABEL_done goal" and goal.outcome == "goal"


def test_operators_anywhere_and_comments() -> None:
    text = """# a comment line
    a_really_long_action_name_1;   # a trailing comment
    { another_quite_long_action; robot_0#goto_kitchen } || { short }
    ; final_one
    """
    plan = text_plan(text)
    assert plan.actions == [
        "a_really_long_action_name_1", "another_quite_long_action", "robot_0#goto_kitchen", "short", "final_one"
    ]
    assert events(plan)["result"] == "goal"


def test_inline_rules() -> None:
    plan = text_plan("goto_a ! *if* c *do* say_x; skip_action !; say_b; ! *if* d *do* fail_plan: stopped ! say_c")
    names = [t.name for t in plan.transitions]
    assert "goto_a.interrupt [c]" in names and "say_b.interrupt [d]" in names
    assert [p.name for p in plan.places if p.label.fail] == ["stopped fail"]
    ev = events(plan, conditions={"c": [(2, 2)]})
    assert ev["events"]["2"] == [["interrupt", "goto_a"]] and ev["result"] == "goal"
    rec = dry_run(plan, 40, {}, {"d": [(5, 5)]})
    assert (rec.result, rec.outcome) == ("fail", "stopped")
    # *before* / *after* inline forms, and the failure form
    plan = text_plan("a ! *before* (not ready) *do* skip_action ! ; b ! *after* (not ok) *do* restart_action !")
    names = [t.name for t in plan.transitions]
    assert "a.start [ready]" in names and "b.end [(and b.finished ok)]" in names


def test_inline_rule_on_a_timed_action_and_after_a_group() -> None:
    plan = text_plan("goto_x|30 ! *if* c *do* skip_action !; { a } || { b } ! *if* d *do* goal !")
    woven = {t[0]: t for t in arcs(plan)}
    assert woven["goto_x.interrupt [c]"][1] == ["goto_x.exec", "wait_30.exec"]
    assert woven["b.interrupt [d]"][1] == ["b.exec"]  # the previous action in the text


def test_sidecar_rule_files(tmp_path: Path) -> None:
    (tmp_path / "p.plan").write_text("goto_a; say_b\n")
    (tmp_path / "p.er").write_text("*if* c *during* goto *do* fail_plan\n")
    (tmp_path / "p.rules.yaml").write_text("rules:\n  - {if: d, during: say, do: [goal]}\n")
    plan = load_plan(tmp_path / "p.plan")
    names = [t.name for t in plan.transitions]
    assert "goto_a.interrupt [c]" in names and "say_b.interrupt [d]" in names
    alone = read_text_plan(b"goto_a; say_b", str(tmp_path / "p.plan"), sidecar=False)
    assert len(alone.transitions) == 4


# -- errors ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, line, column, message",
    [
        ("a; b c", 1, 6, "expected ';'"),
        ("a;\n  b %", 2, 5, "unexpected character"),
        ("a; { b; c", 1, 10, "expected '}'"),
        ("a; < c ? b ; d", 1, 15, "expected ':' or '>'"),
        ("a; < c b >", 1, 11, "expected '?'"),
        ("a; < (and c ? b >", 1, 7, "condition does not parse"),
        ("a|x", 1, 3, "positive number"),
        ("a|0", 1, 3, "positive number"),
        ("a; GOTO_nowhere", 1, 4, "no LABEL_nowhere"),
        ("LABEL_x; a; LABEL_x; b", 1, 13, "already defined at t.plan:1:1"),
        ("a; GOTO_x; b; LABEL_x", 1, 12, "unreachable"),
        ("! *if* c *do* skip_action ! a", 1, 1, "no"),
        ("a ! *if* c *do* say_x !", 1, 17, "must end with"),
        ("a ! *if* c skip_action !", 1, 5, "two parts"),
        ("a ! *if* c *do* skip_action", 1, 3, "not closed"),
        ("{ a; GOTO_x } || { b }; LABEL_x", 1, 3, "cannot end with a GOTO"),
        ("   # nothing but a comment", 1, 1, "no action"),
        ("a; {}", 1, 4, "empty"),
        ("a; LABEL_", 1, 4, "needs a label name"),
        ("a; > b", 1, 4, "unexpected '>'"),
        ("a ||", 1, 5, "found the end of the plan"),
    ],
)
def test_errors_are_located(text: str, line: int, column: int, message: str) -> None:
    with pytest.raises(PlanError) as err:
        text_plan(text)
    loc = err.value.location
    assert message in err.value.message
    assert (loc.file, loc.line, loc.column) == ("t.plan", line, column)


def test_error_in_a_sidecar_rule_file_names_it(tmp_path: Path) -> None:
    (tmp_path / "p.plan").write_text("goto_a\n")
    (tmp_path / "p.er").write_text("# rules\n*if* c *during* goto *do* nothing_to_end\n")
    with pytest.raises(PlanError) as err:
        load_plan(tmp_path / "p.plan")
    assert err.value.location.file.endswith("p.er") and err.value.location.line == 2


# -- the PNPgen corpus ----------------------------------------------------------------------

DIAG_ACTIONS = ("goto_printer", "wait_30", "say_hello", "goto_home", "wait_15", "say_MoveAway",
                "waitfor_freespace", "lookForPerson")


def scenarios(seed: int, actions: tuple[str, ...], atoms: tuple[str, ...], n: int) -> list[tuple[dict, dict]]:
    """Random durations and condition windows (equal durations of rivals included)."""
    rng = random.Random(seed)
    out = []
    for _ in range(n):
        durations = {a: rng.randint(1, 10) for a in actions if rng.random() < 0.8}
        conditions = {}
        for atom in atoms:
            windows = []
            for _ in range(rng.randint(0, 3)):
                lo = rng.randint(1, 40)
                windows.append((lo, lo + rng.randint(0, 12)))
            if windows:
                conditions[atom] = windows
        out.append((durations, conditions))
    return out


def same_behaviour(a: Plan, b: Plan, cases: list[tuple[dict, dict]], steps: int = 60) -> None:
    for durations, conditions in cases:
        for strict in (False, True):
            x = dry_run(a, steps, durations, conditions, strict=strict).normal_form()
            y = dry_run(b, steps, durations, conditions, strict=strict).normal_form()
            assert x == y, (durations, conditions, strict)


def test_diag_printer_with_rules_matches_pnpgen(shared_pnp: Path) -> None:
    import json

    generated = load_plan(PNPGEN / "DIAG_printer_linear_er.pnml")
    ours = load_plan(PNPGEN / "DIAG_printer.plan")  # DIAG_printer.er is beside it
    assert any("interrupt [" in t.name for t in ours.transitions)
    (case,) = [c for c in json.loads((shared_pnp / "traces" / "cases.json").read_text()) if c["name"] == "DIAG_printer_linear_er"]
    conds = {k: [tuple(int(x) for x in v.split("-"))] for k, v in case["conditions"].items()}
    rec = dry_run(ours, case["steps"], case["durations"], conds)
    assert rec.normal_form() == case["expected"]
    same_behaviour(ours, generated, [(case["durations"], conds)])
    same_behaviour(ours, generated, scenarios(1, DIAG_ACTIONS, ("personhere", "closetotarget"), 150))


def test_diag_printer_without_rules_matches_pnpgen(shared_pnp: Path, tmp_path: Path) -> None:
    shutil.copy(PNPGEN / "DIAG_printer.plan", tmp_path)  # alone: no .er beside it
    ours = load_plan(tmp_path / "DIAG_printer.plan")
    generated = load_plan(PNPGEN / "DIAG_printer_linear.pnml")
    assert sorted(t.name for t in ours.transitions) == sorted(t.name for t in generated.transitions)
    same_behaviour(ours, generated, scenarios(2, DIAG_ACTIONS[:5], (), 80))


def test_rules_woven_into_a_pnpgen_net_match_pnpgen(shared_pnp: Path) -> None:
    woven = apply_rules(load_plan(PNPGEN / "DIAG_printer_linear.pnml"), parse_rules_file(PNPGEN / "DIAG_printer.er"))
    generated = load_plan(PNPGEN / "DIAG_printer_linear_er.pnml")
    same_behaviour(woven, generated, scenarios(3, DIAG_ACTIONS, ("personhere", "closetotarget"), 60))


@pytest.mark.parametrize(
    "plan, pnml, actions, atoms",
    [
        ("test2.plan", "test2.pnml", ("A_5", "B", "C"), ("phi",)),
        ("par1.plan", "par1.pnml", ("A", "B", "C", "D"), ()),
    ],
)
def test_text_plans_match_pnpgen(shared_pnp: Path, plan: str, pnml: str, actions: tuple, atoms: tuple) -> None:
    same_behaviour(load_plan(PNPGEN / plan), load_plan(PNPGEN / pnml), scenarios(4, actions, atoms, 60))


def test_f2_has_one_fail_place(shared_pnp: Path) -> None:
    ours = load_plan(PNPGEN / "f2.plan")
    generated = load_plan(PNPGEN / "f2.pnml")
    assert [p.name for p in ours.places if p.label.fail] == ["fail"]
    assert [p.name for p in generated.places if p.label.fail] == ["fail", "fail"]
    cases = scenarios(5, ("goto_a", "say_b", "say_sorry"), ("c1", "c2"), 60)
    for durations, conditions in cases:  # pnpy's default: the first fail place marked fails
        assert events(ours, 30, durations, conditions) == events(generated, 30, durations, conditions)
    # strict (upstream) semantics: all fail places must be marked, so PNPgen's two never fail
    assert dry_run(ours, 6, {"goto_a": 9}, {"c1": [(2, 2)]}, strict=True).result == "fail"
    assert dry_run(generated, 6, {"goto_a": 9}, {"c1": [(2, 2)]}, strict=True).result == "running"
