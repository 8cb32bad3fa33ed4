"""Large and hostile plan files: bounded work, and one located error line past the limits.

The speed claims are checked as bounded behaviour (sparse markings, a state budget, a
timeout), never as timings; benchmarks/bench_validate.py measures them.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from pnpy.petri.net import PetriNet
from pnpy.petri.reachability import explore
from tests.helpers import run_cli

LOCATED = re.compile(r"^.+:\d+:\d+: error: .+$")


def chain(n: int) -> PetriNet:
    """A sequence of n transitions over n + 1 places, one token at the start."""
    net = PetriNet("chain")
    for i in range(n + 1):
        net.add_place(f"p{i}", 1 if i == 0 else 0)
    for i in range(n):
        net.add_transition(f"t{i}")
        net.add_arc(f"p{i}", f"t{i}")
        net.add_arc(f"t{i}", f"p{i + 1}")
    return net


def one_error(res, path: Path) -> str:
    """The single located error line of a failed command (stdout or stderr)."""
    lines = (res.out + res.err).strip().splitlines()
    assert res.code == 1, res.out + res.err
    assert len(lines) == 1, lines
    assert lines[0].startswith(str(path)) and LOCATED.match(lines[0]), lines[0]
    assert "Traceback" not in res.err
    return lines[0]


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


# -- size: sparse markings, a state budget ---------------------------------------------------


def test_markings_are_stored_sparse() -> None:
    r = explore(chain(5000))
    assert r.complete and len(r) == 5001
    assert all(len(r.sparse(i)) == 1 for i in range(len(r)))  # one marked place each, not 5001 counts
    assert r.markings[3] == tuple(1 if p == 3 else 0 for p in range(5001))
    assert r.index_of(r.markings[4000]) == 4000


def test_state_budget_stops_with_incomplete() -> None:
    r = explore(chain(5000), max_markings=100)
    assert not r.complete and len(r) == 100
    assert "max_markings=100" in r.message


@pytest.mark.timeout(120)
def test_ten_thousand_step_plan_validates_analyzes_and_dry_runs(tmp_path: Path) -> None:
    plan = write(tmp_path, "big.yaml", "plan: big\nsteps: [" + ", ".join(f"a{i}" for i in range(10_000)) + "]\n")
    res = run_cli("validate", str(plan))
    assert res.code == 0 and res.out == "", res.out + res.err
    res = run_cli("analyze", str(plan), "--json")
    summary = json.loads(res.out)
    assert summary["complete"] and summary["markings"] == 20_001 and summary["goal_reachable"]
    res = run_cli("dry-run", str(plan), "--steps", "30000", "--duration", "a9999=1")
    assert res.out.strip().splitlines()[-1].startswith("goal at step")


def test_validate_reports_an_incomplete_exploration(tmp_path: Path) -> None:
    plan = write(tmp_path, "big.yaml", "plan: big\nsteps: [" + ", ".join(f"a{i}" for i in range(300)) + "]\n")
    res = run_cli("validate", str(plan), "--max-markings", "50")
    assert res.code == 0
    assert "stopped at max_markings=50" in res.out
    res = run_cli("analyze", str(plan), "--max-markings", "50")
    assert "INCOMPLETE" in res.out


@pytest.mark.timeout(60)
def test_an_aliased_guard_is_parsed_once(tmp_path: Path) -> None:
    guard = " or ".join(f"c{i}" for i in range(800))
    plan = write(tmp_path, "g.yaml", "plan: g\nsteps:\n  - wait: &g " + guard + "\n" + "  - wait: *g\n" * 1000)
    res = run_cli("validate", str(plan), "-q")
    assert res.code == 0, res.out + res.err


# -- limits: alias expansion, names, nesting ----------------------------------------------------


def test_alias_expansion_past_the_text_budget(tmp_path: Path) -> None:
    plan = write(tmp_path, "a.yaml", "plan: a\nsteps:\n  - &big " + "w" * 100_000 + "\n" + "  - *big\n" * 2000)
    line = one_error(run_cli("validate", str(plan)), plan)
    assert "expands to more than 16 MiB of text" in line


def test_aliased_guard_past_the_text_budget(tmp_path: Path) -> None:
    guard = " or ".join(f"c{i}" for i in range(8000))
    plan = write(tmp_path, "g.yaml", "plan: g\nsteps:\n  - wait: &g " + guard + "\n" + "  - wait: *g\n" * 1000)
    assert "expands to more than" in one_error(run_cli("validate", str(plan)), plan)


@pytest.mark.parametrize("step", ["{action: W}", "W", "{subplan: W}", "{action: a, name: W}"])
def test_executable_names_longer_than_255(tmp_path: Path, step: str) -> None:
    plan = write(tmp_path, "n.yaml", f"plan: n\nsteps:\n  - {step.replace('W', 'w' * 300)}\n")
    line = one_error(run_cli("validate", str(plan)), plan)
    assert ":3:" in line and "longer than 255 characters" in line and "w" * 100 not in line


def test_pnml_action_name_too_long_for_a_file_name(tmp_path: Path) -> None:
    name = "x" * 300
    pnml = write(
        tmp_path,
        "long.pnml",
        '<pnml><net id="n">'
        '<place id="p0"><name><value>init</value></name><initialMarking><value>1</value></initialMarking></place>'
        f'<place id="p1"><name><value>{name}.exec</value></name></place>'
        f'<transition id="t1"><name><value>{name}.start</value></name></transition>'
        '<arc id="a1" source="p0" target="t1"/><arc id="a2" source="t1" target="p1"/>'
        "</net></pnml>",
    )
    res = run_cli("validate", str(pnml), "-q")
    assert res.code == 0 and "Errno" not in res.out + res.err


def nested_lists(depth: int) -> str:
    return "plan: d\nsteps:\n  - " + "[" * depth + "a" + "]" * depth + "\n"


def nested_do(depth: int) -> str:
    text, indent = "plan: d\nsteps:\n", "  "
    for _ in range(depth):
        text += indent + "- do:\n"
        indent += "  "
    return text + indent + "- a\n"


@pytest.mark.parametrize("text", [nested_lists(500), nested_do(500), nested_do(150)], ids=["lists", "do500", "do150"])
def test_deep_nesting_is_a_located_error(tmp_path: Path, text: str) -> None:
    plan = write(tmp_path, "deep.yaml", text)
    line = one_error(run_cli("validate", str(plan)), plan)
    assert "nest" in line


def test_nesting_under_the_limit_compiles(tmp_path: Path) -> None:
    plan = write(tmp_path, "deep.yaml", nested_do(99))
    res = run_cli("validate", str(plan))
    assert res.code == 0, res.out + res.err


# -- characters YAML refuses ------------------------------------------------------------------


@pytest.mark.parametrize(
    "text, where, code",
    [
        ('plan: b\nsteps:\n  - "x\x07y"\n', ":3:7:", "U+0007"),
        ('plan: b\nsteps:\n  - "x\x1by"\n', ":3:7:", "U+001B"),
        ("plan: b\nsteps:\n  - x\ufffey\n", ":3:6:", "U+FFFE"),
        ("\x07plan: b\nsteps: [a]\n", ":1:1:", "U+0007"),
        ("plan: b\n# " + "x" * 9000 + "\nsteps:\n  - a\x00b\n", ":4:6:", "U+0000"),
    ],
    ids=["bel", "esc", "fffe", "first-char", "nul-after-8k"],
)
def test_control_characters_are_located(tmp_path: Path, text: str, where: str, code: str) -> None:
    plan = write(tmp_path, "c.yaml", text)
    line = one_error(run_cli("validate", str(plan)), plan)
    assert where in line and code in line


def test_bindings_files_get_the_same_checks(tmp_path: Path) -> None:
    from pnpy.runtime.actions.bindings import load_bindings

    path = write(tmp_path, "b.bindings.yaml", "actions:\n  say: \"a\x07\"\n")
    with pytest.raises(Exception) as info:
        load_bindings(path)
    assert re.match(rf"^{re.escape(str(path))}:2:\d+: .*U\+0007", str(info.value)), str(info.value)


def test_deep_nesting_is_located_without_libyaml_too(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """PyYAML's pure-Python composer recurses and overflows on deep nesting: the error still
    names the line and column where the nesting goes past the limit."""
    import yaml

    from pnpy.core import located_yaml

    monkeypatch.setattr(located_yaml, "_Loader", yaml.SafeLoader)
    plan = write(tmp_path, "deep.yaml", nested_lists(3000))
    line = one_error(run_cli("validate", str(plan)), plan)
    assert f"{plan}:3:" in line and "nest" in line, line
