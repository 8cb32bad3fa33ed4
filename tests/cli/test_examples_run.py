"""Every example plan runs with `pnpy run --virtual-clock` on the demo actions, to the outcome
its structure says (the dry-run behaviour of each construct is in tests/formats/yamlplan/)."""

from __future__ import annotations

import pytest

from tests.helpers import ROOT, run_cli

EXAMPLES = ROOT / "plans" / "examples"
BINDINGS = EXAMPLES / "demo.bindings.yaml"

# plan -> (exit code, the words the result line must contain)
EXPECTED = {
    "describe_with_stop.yaml": (0, "goal reached: ended"),
    "fetch_leaflet.yaml": (0, "goal reached: delivered"),
    "greeter.yaml": (0, "goal reached: accepted"),  # personHere and saidYes hold in the bindings
    "tour.yaml#art": (0, "goal reached: ended"),
    "tour.yaml#death": (0, "goal reached: ended"),
    "patrol.yaml": (3, "plan failed: outcome time-limit"),  # patrols until `closing`, which never comes
}


@pytest.mark.parametrize("plan", sorted(EXPECTED))
def test_example_runs_to_its_outcome(plan: str) -> None:
    code, words = EXPECTED[plan]
    res = run_cli("run", str(EXAMPLES / plan), "--actions", str(BINDINGS), "--virtual-clock", "--max-seconds", "300", "-q")
    assert res.code == code, res.out + res.err
    assert words in res.out


def test_every_example_is_listed() -> None:
    files = {p.name for p in EXAMPLES.glob("*.yaml") if not p.name.endswith((".data.yaml", ".bindings.yaml"))}
    assert files == {name.split("#")[0] for name in EXPECTED}
