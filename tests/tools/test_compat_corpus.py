"""Every case of the PNP corpus reproduced by `pnpy dry-run --trace jsonl` (docs/semantics.md §6).

The four plans where upstream's result comes from its defects are checked against pnpy's
documented result (docs/semantics.md §8) instead of the upstream trace.
"""

from __future__ import annotations

import json

import pytest

from tests.helpers import SHARED_PNP, run_cli, run_pnpy_process

CASES = json.loads((SHARED_PNP / "traces" / "cases.json").read_text()) if SHARED_PNP.is_dir() else []

# pnpy's own results on the defect plans, derived by hand from docs/semantics.md §8:
# - parallel: one instance per action place, so each `action1` runs its own 2 steps (ends at
#   step 4, not 3), and the goal place reached with 2 tokens ends the plan (goal >= 1).
# - f2: the first fail place marked ends the plan as a fail.
# - superplan and SimpleConditionalPlan: pnpy agrees with the upstream trace.
PNPY_RESULTS = {
    "parallel_goal2tokens": {
        "events": {"2": [["start", "action1"], ["start", "action1"]], "4": [["end", "action1"], ["end", "action1"]]},
        "result": "goal",
    },
    "two_fail_places": {
        "events": {"1": [["start", "goto_a"]], "2": [["interrupt", "goto_a"]]},
        "result": "fail",
    },
}


def normal_form(jsonl: str) -> dict:
    events: dict[str, list[list[str]]] = {}
    result = None
    for line in jsonl.splitlines():
        obj = json.loads(line)
        if "result" in obj:
            result = obj["result"]
        else:
            events.setdefault(str(obj["step"]), []).append([obj["event"], obj["action"]])
    return {"events": {k: sorted(v) for k, v in events.items()}, "result": result}


def dry_run_args(case: dict) -> list[str]:
    args = ["dry-run", str(SHARED_PNP / case["plan"]), "--steps", str(case["steps"]), "--trace", "jsonl"]
    for name, n in case["durations"].items():
        args += ["--duration", f"{name}={n}"]
    for atom, window in case["conditions"].items():
        args += ["--condition", f"{atom}={window}"]
    return args


@pytest.mark.parametrize("case", CASES, ids=[c["name"] for c in CASES])
def test_case_reproduced(case: dict, shared_pnp) -> None:
    res = run_cli(*dry_run_args(case))
    assert res.code == 0, res.err
    expected = PNPY_RESULTS.get(case["name"], case["expected"])
    assert normal_form(res.out) == expected


def test_defect_plans_documented_differences_are_real(shared_pnp) -> None:
    """The overrides above must actually differ from upstream (else they are stale)."""
    by_name = {c["name"]: c for c in CASES}
    for name, ours in PNPY_RESULTS.items():
        assert ours != by_name[name]["expected"]


def test_strict_mode_reproduces_upstream_goal_rule(shared_pnp) -> None:
    case = next(c for c in CASES if c["name"] == "two_fail_places")
    res = run_cli(*dry_run_args(case), "--strict")
    assert normal_form(res.out) == case["expected"]


def test_last_line_is_the_result(shared_pnp) -> None:
    case = next(c for c in CASES if c["name"] == "ending_plan")
    res = run_cli(*dry_run_args(case))
    last = json.loads(res.out.splitlines()[-1])
    assert last == {"step": 7, "result": "goal"}


def test_dry_run_as_a_real_process(shared_pnp) -> None:
    case = next(c for c in CASES if c["name"] == "plan2")
    proc = run_pnpy_process(*dry_run_args(case))
    assert proc.returncode == 0, proc.stderr
    assert normal_form(proc.stdout) == case["expected"]


def test_every_corpus_plan_loads_and_validates(shared_pnp) -> None:
    res = run_cli("validate", str(shared_pnp / "plans"), str(shared_pnp / "pnpgen"))
    assert "error" not in res.out, res.out
    assert res.code == 0
