"""Bindings files and the registry: formats, lookups, parameter checks, located errors."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from pnpy.core.diagnostics import Location
from pnpy.core.plan import PlanBuilder
from pnpy.formats.loader import load_plan
from pnpy.runtime.actions import DEFAULT_TIMEOUT, Action, BindingError, Param, Registry, RegistryError, bind, parse_bindings
from pnpy.runtime.actions.bindings import load_bindings
from tests.helpers import FIXTURES as FIXTURE_ROOT
from tests.helpers import ROOT

REPO = ROOT
FIXTURES = FIXTURE_ROOT / "run"

DEMO_MODULE = '''
from pnpy.runtime.actions import Action, Param

class Say(Action):
    params = {"text": Param(str, default=""), "volume": Param(float, default=0.5)}
    positional = ("text",)

class Wait(Action):
    params = {"seconds": float}
    positional = ("seconds",)
    timeout = 99.0

class GotoAction(Action):
    params = {"target": str, "speed": Param(float, default=1.0)}
    positional = ("target",)
'''


@pytest.fixture
def actions_dir(tmp_path: Path) -> Path:
    d = tmp_path / "actions"
    d.mkdir()
    (d / "sim.py").write_text(DEMO_MODULE)
    return d


def write(tmp_path: Path, text: str, name: str = "b.yaml") -> Path:
    path = tmp_path / name
    path.write_text(textwrap.dedent(text).lstrip())
    return path


def one_place_plan(action: str, params: dict | None = None, source: str = "mem.yaml"):
    b = PlanBuilder("mem", source)
    loc = Location(source, 3, 5)
    b.add_place("init", "init", 1, loc)
    b.add_place("p", f"{action}.exec", 0, Location(source, 7, 3), params=params)
    b.add_place("ok", "goal", 0, loc)
    b.add_transition("t1", f"{action}.start", loc)
    b.add_transition("t2", f"{action}.end", loc)
    b.add_arc("init", "t1", 1, loc)
    b.add_arc("t1", "p", 1, loc)
    b.add_arc("p", "t2", 1, loc)
    b.add_arc("t2", "ok", 1, loc)
    return b.build()


def error_of(tmp_path: Path, text: str) -> str:
    with pytest.raises(BindingError) as info:
        load_bindings(write(tmp_path, text))
    return str(info.value)


# -- the file format ------------------------------------------------------------------------------


def test_forms_and_matching_order(tmp_path):
    b = parse_bindings(
        textwrap.dedent(
            """
            timeout: 30
            actions:
              goto_*: sim.goto
              goto_home:
                impl: sim.goto
                params: {speed: 0.2}
                timeout: 5
              "*": sim.wait
            conditions:
              closed_world: true
              fluents: {obstacle: false, door: null}
            """
        )
    )
    assert b.timeout == 30.0
    assert b.match("goto_home").pattern == "goto_home"  # exact beats an earlier glob
    assert b.match("goto_A").pattern == "goto_*"  # first glob in file order
    assert b.match("say_hi").pattern == "*"
    home = b.match("goto_home")
    assert (home.impl, home.params, home.timeout) == ("sim.goto", {"speed": 0.2}, 5.0)
    assert b.conditions.closed_world is True
    assert b.conditions.fluents == {"obstacle": False, "door": None}


@pytest.mark.parametrize(
    "text, where, words",
    [
        ("actions:\n  say: [unclosed\n", ":3:1", "does not parse"),
        ("actions:\n  say: sim.say\nfoo: 1\n", ":3:1", "unknown key 'foo'"),
        ("actions:\n  say:\n    impl: sim.say\n    timeot: 3\n", ":4:5", "unknown key 'timeot'"),
        ("actions:\n  say:\n    impl: sim.say\n    timeout: -1\n", ":4:14", "positive number"),
        ("actions:\n  say: sim.say\n  say: sim.wait\n", ":3:3", "duplicate key 'say'"),
        ("actions:\n  say:\n    impl: 3\n", ":3:11", "impl must be a reference"),
        ("actions:\n  say:\n    params: [1, 2]\n", ":3:13", "params must be a mapping"),
        ("timeout: 3\n", ":1:1", "missing 'actions:'"),
        ("actions:\n  say: sim.say\nconditions:\n  fluents: {a: maybe}\n", ":4:16", "fluent 'a'"),
        ("", ":1:1", "empty bindings file"),
    ],
)
def test_file_errors_are_located(tmp_path, text, where, words):
    message = error_of(tmp_path, text)
    assert message.startswith(str(tmp_path / "b.yaml") + where) or (where in message.split(": ")[0]), message
    assert words in message


def test_missing_file_is_a_located_error(tmp_path):
    with pytest.raises(BindingError, match="no such bindings file"):
        load_bindings(tmp_path / "nope.yaml")


# -- binding a plan ---------------------------------------------------------------------------------


def test_bind_fills_parameters_from_defaults_name_bindings_and_place(tmp_path, actions_dir):
    path = write(
        tmp_path,
        """
        actions_dir: actions
        actions:
          goto_*: {impl: sim.goto, params: {speed: 0.3}}
        """,
    )
    b = load_bindings(path)
    factory = bind(one_place_plan("goto_A"), b)
    spec = factory.specs[("goto_A", 1)]
    assert dict(spec.args) == {"target": "A", "speed": 0.3}
    assert (spec.action, spec.impl, spec.cls.__name__) == ("goto", "sim.goto", "GotoAction")
    # the plan place's own parameters win (YAML plans)
    factory = bind(one_place_plan("goto_A", {"speed": 2}), b)
    assert factory.specs[("goto_A", 1)].args.speed == 2.0


def test_name_parts_are_converted_to_declared_types(tmp_path, actions_dir):
    b = load_bindings(write(tmp_path, "actions_dir: actions\nactions:\n  wait_*: sim.wait\n"))
    spec = bind(one_place_plan("wait_30"), b).specs[("wait_30", 1)]
    assert spec.args.seconds == 30.0 and isinstance(spec.args.seconds, float)


def test_timeout_precedence(tmp_path, actions_dir):
    text = """
        actions_dir: actions
        timeout: 40
        actions:
          wait_*: sim.wait
          say_*: {impl: sim.say, timeout: 7}
          goto_*: sim.goto
        """
    b = load_bindings(write(tmp_path, text))
    t = lambda name, params=None: bind(one_place_plan(name, params), b).specs[(name, 1)].timeout  # noqa: E731
    assert t("say_hi", {"timeout": 3}) == 3.0  # the plan place
    assert t("say_hi") == 7.0  # the binding entry
    assert t("wait_1") == 99.0  # the action class
    assert t("goto_A") == 40.0  # the file's default
    bare = load_bindings(write(tmp_path, "actions_dir: actions\nactions:\n  goto_*: sim.goto\n", "c.yaml"))
    assert bind(one_place_plan("goto_A"), bare).specs[("goto_A", 1)].timeout == DEFAULT_TIMEOUT
    inf = load_bindings(write(tmp_path, "actions_dir: actions\ntimeout: .inf\nactions:\n  goto_*: sim.goto\n", "d.yaml"))
    assert bind(one_place_plan("goto_A"), inf).specs[("goto_A", 1)].timeout is None


def bind_error(tmp_path: Path, text: str, action: str = "goto_A", params: dict | None = None) -> str:
    b = load_bindings(write(tmp_path, text))
    with pytest.raises(BindingError) as info:
        bind(one_place_plan(action, params), b)
    return str(info.value)


def test_parameter_errors_point_at_where_the_value_was_written(tmp_path, actions_dir):
    head = "actions_dir: actions\nactions:\n  goto_*:\n    impl: sim.goto\n    params:\n"
    msg = bind_error(tmp_path, head + "      speed: fast\n")
    assert msg.startswith(f"{tmp_path / 'b.yaml'}:6:14:") and "parameter 'speed': expected float, got 'fast'" in msg
    msg = bind_error(tmp_path, head + "      sped: 1\n")
    assert ":6:13:" in msg and "unknown parameter 'sped'" in msg and "target, speed" in msg
    # a bad value in the executable's name is the plan's fault: located at the place
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  wait_*: sim.wait\n", "wait_abc")
    assert msg.startswith("mem.yaml:7:3:") and "expected float, got 'abc'" in msg
    # an exact binding does not read the name, so the required target is missing
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  goto_A: sim.goto\n")
    assert ":3:3:" in msg and "missing required parameter 'target'" in msg
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  goto_*: sim.goto\n", "goto_A_B")
    assert msg.startswith("mem.yaml:7:3:") and "carries 2 parameter(s)" in msg
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  goto_*: sim.goto\n", params={"speed": "x"})
    assert msg.startswith("mem.yaml:7:3:")


def test_unresolvable_implementations_are_located(tmp_path, actions_dir):
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  goto_*: {impl: sim.fly}\n")
    assert ":3:18:" in msg and "has no action 'fly'" in msg and "goto" in msg
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  say_*: sim.say\n", "dance_now")
    assert msg.startswith("mem.yaml:7:3:") and "no action implementation named 'dance'" in msg
    assert "add one to the bindings file" in msg
    (actions_dir / "broken.py").write_text("from pnpy.runtime.actions import Action\n\nclass Bad(Action)\n    pass\n")
    msg = bind_error(tmp_path, "actions_dir: actions\nactions:\n  goto_*: broken.bad\n")
    assert msg.startswith(f"{actions_dir / 'broken.py'}:3:") and "syntax error" in msg


def test_bindings_from_code_and_the_repo_demo_actions():
    tour = load_plan(FIXTURES / "tour.pnml")
    b = load_bindings(REPO / "tests" / "fixtures" / "run" / "tour_bindings.yaml")
    factory = bind(tour, b)  # the demo module comes from the repository's actions/ folder
    names = {k[0]: v.cls.__name__ for k, v in factory.specs.items()}
    assert names == {"say_hello": "Say", "wait_2": "Wait", "goto_A": "Goto"}


# -- the registry's reference forms ------------------------------------------------------------------


def test_registry_forms(tmp_path, actions_dir, monkeypatch):
    reg = Registry([actions_dir], use_entry_points=False)
    assert reg.resolve("sim.say").__name__ == "Say"
    assert reg.resolve("say").__name__ == "Say"  # bare name across folder modules
    assert reg.resolve("goto").__name__ == "GotoAction"  # class name minus "Action"
    assert reg.resolve("sim:Wait").__name__ == "Wait"
    pkg = tmp_path / "site" / "robotpkg"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "moves.py").write_text("from pnpy.runtime.actions import Action\n\nclass Dock(Action):\n    pass\n\nNOT_ACTION = 3\n")
    monkeypatch.syspath_prepend(str(tmp_path / "site"))
    assert reg.resolve("robotpkg.moves:Dock").__name__ == "Dock"
    with pytest.raises(RegistryError, match="not a subclass"):
        reg.resolve("robotpkg.moves:NOT_ACTION")
    with pytest.raises(RegistryError, match="cannot import"):
        reg.resolve("robotpkg.nothere:X")
    assert set(reg.available()) >= {"say", "wait", "goto"}


def test_registry_ambiguous_bare_name(tmp_path, actions_dir):
    (actions_dir / "other.py").write_text("from pnpy.runtime.actions import Action\n\nclass Say(Action):\n    pass\n")
    with pytest.raises(RegistryError, match="ambiguous"):
        Registry([actions_dir], use_entry_points=False).resolve("say")


def test_registry_entry_points(tmp_path, monkeypatch):
    site = tmp_path / "site"
    site.mkdir()
    (site / "beeper_actions.py").write_text("from pnpy.runtime.actions import Action\n\nclass Beep(Action):\n    pass\n")
    dist = site / "beeper-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: beeper\nVersion: 0.1\n")
    (dist / "entry_points.txt").write_text("[pnpy.actions]\nbeep = beeper_actions:Beep\n")
    monkeypatch.syspath_prepend(str(site))
    cls = Registry([]).resolve("beep")
    assert cls.__name__ == "Beep" and issubclass(cls, Action)


def test_param_declarations_and_args_are_read_only():
    class Spd(Action):
        params = {"v": Param(float, default=1.0, doc="m/s"), "name": str | None}

    b = parse_bindings("actions:\n  spd_x: {params: {name: null}}\n")
    b.classes["spd"] = Spd
    spec = bind(one_place_plan("spd_x"), b, registry=Registry([], use_entry_points=False)).specs[("spd_x", 1)]
    assert dict(spec.args) == {"v": 1.0, "name": None}
    with pytest.raises(AttributeError):
        spec.args.v = 3


def test_actions_folders_are_found_from_the_plan_and_bindings_upwards(tmp_path, monkeypatch):
    from pnpy.runtime.actions.registry import find_actions_dirs

    project = tmp_path / "proj"
    (project / "actions").mkdir(parents=True)
    (project / "pyproject.toml").write_text("")
    (project / "plans" / "museum").mkdir(parents=True)
    (project / "plans" / "museum" / "actions").mkdir()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    found = find_actions_dirs(project / "plans", project / "plans" / "museum")
    assert found == [(project / "actions").resolve(), (project / "plans" / "museum" / "actions").resolve()]
    outside = tmp_path / "outside" / "deep"
    outside.mkdir(parents=True)
    assert find_actions_dirs(outside) == []  # no actions/ up to the filesystem root, none in cwd
