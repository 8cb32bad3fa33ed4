"""Steps that run an executable: actions, sensing actions, sub-plans and timed waits.

Every one is PNP's action pattern, `entry -[X.start]-> X.exec -[X.end]-> exit`, where X is the
executable name: the action followed by its parameter values as written (`goto` with
`{to: kitchen}` runs `goto_kitchen`), or the step's `name:`. The parameters themselves travel
in `PlanPlace.params` for the action layer, with `timeout` among them when given.

- `on_timeout: STEPS` adds `[(and timeout_X_N (not X.finished))] X.interrupt` to those steps
  (`timeout_X_N` is the condition layer's built-in "X has run N seconds");
- `on_fail: STEPS` adds `[(and X.failed (not X.finished))] X.fail` to those steps (the guard
  spelt out so that analysis sees the end and the failure exclude each other);
- a sensing step ends its action on the branch whose guard holds first: `[c] X.end`;
- a sub-plan is an action place named after the plan it runs (`S.exec`);
- `wait: c` with `timeout: N` runs `wait_N` and leaves on `[c] wait_N.end`, or on
  `[(and wait_N.finished (not c))] wait_N.end` into `on_timeout`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import yaml

from pnpy.core.guards import And, Atom, Guard, Not
from pnpy.formats.files import PLAN_EXTENSIONS, find_subplan_file
from pnpy.formats.yamlplan.nodes import (
    Map,
    construct,
    did_you_mean,
    fail,
    integer,
    is_null,
    loc,
    mapping,
    seconds,
    text,
)
from pnpy.formats.yamlplan.step_records import Branch, Exit
from pnpy.formats.yamlplan.syntax import BUILTIN_ACTIONS, EXECUTABLE, MAX_NAME_LENGTH, PARAM_WORD, clip

if TYPE_CHECKING:
    from pnpy.formats.yamlplan.compiler import Compiler


def plain_action(c: Compiler, word: str, node: yaml.Node, entry: int) -> int:
    """A step written as a bare word: the executable of that name, without parameters."""
    check_length(word, node)
    if not EXECUTABLE.fullmatch(word):
        raise fail(f"{word!r} is not an action name (letters, digits, _ - + @ #; no dots or blanks)", node)
    _check_declared(c, word, node, None, bare=True)
    place = _start(c, word, {}, node, entry)
    return _finish(c, word, place, None, node)


def action_step(c: Compiler, m: Map, entry: int) -> int:
    action_node = m["action"]
    exec_name, params = _executable(c, m, action_node)
    place = _start(c, exec_name, params, m.node, entry)
    return _finish(c, exec_name, place, m, m.node)


def sense_step(c: Compiler, m: Map, entry: int) -> int | None:
    if "if" not in m and "cases" not in m:
        raise fail("a sensing step branches on what it senses: give it `if:`/`then:` or `cases:`", m.node)
    exec_name, params = _executable(c, m, m["sense"])
    place = _start(c, exec_name, params, m.node, entry)
    return c.branch_out(place, c.branches(m), (f"{exec_name}.end",), loc(m.node))


def subplan_step(c: Compiler, m: Map, entry: int) -> int:
    node = m["subplan"]
    name = text(node, "`subplan:`")
    check_length(name, node)
    if not EXECUTABLE.fullmatch(name):
        raise fail(
            f"sub-plan name {name!r} must be a plan file's name without extension"
            " (letters, digits, _ -); give a path with `file:`",
            node,
        )
    if name == Path(c.plan_file).name.split(".", 1)[0]:
        raise fail(f"plan {name!r} cannot run itself as a sub-plan", node)
    file_node = m.get("file")
    if file_node is not None:
        ref = text(file_node, "`file:`")
        c.subplan_files[name] = ref
        _check_file(c, Path(ref.split("#", 1)[0]), file_node)
    else:
        _check_subplan_beside(c, name, node)
    params = _params(m.get("params"), m)
    place = _start(c, name, params, m.node, entry)
    return _finish(c, name, place, m, m.node)


def wait_step(c: Compiler, m: Map, entry: int) -> int | None:
    guard = c.guard(m["wait"])
    where = loc(m.node)
    if "timeout" not in m:
        if "on_timeout" in m:
            raise fail("`on_timeout:` needs `timeout:`", m.key_node("on_timeout"))
        out = c.net.place("", where)
        c.net.transition(where, (entry,), (out,), guard)
        return out
    wait_for = integer(m["timeout"], "`timeout:` of a wait (whole seconds)", minimum=1)
    exec_name = f"wait_{wait_for}"
    place = _start(c, exec_name, {"seconds": wait_for}, m.node, entry)
    finished = Atom(f"{exec_name}.finished")
    branches = [Branch(guard, None, where), Branch(And((finished, Not(guard))), m.get("on_timeout"), where)]
    return c.branch_out(place, branches, (f"{exec_name}.end",), where)


# -- the action pattern -------------------------------------------------------------------


def check_length(name: str, node: yaml.Node) -> None:
    """An executable name past MAX_NAME_LENGTH is an error (it names a sub-plan file too)."""
    if len(name) > MAX_NAME_LENGTH:
        raise fail(f"executable name {clip(name)} is longer than {MAX_NAME_LENGTH} characters", node)


def _start(c: Compiler, exec_name: str, params: dict[str, Any], node: yaml.Node, entry: int) -> int:
    where = loc(node)
    place = c.net.place(f"{exec_name}.exec", where, params=params)
    c.net.transition(where, (entry,), (place,), calls=(f"{exec_name}.start",))
    return place


def _finish(c: Compiler, exec_name: str, place: int, m: Map | None, node: yaml.Node) -> int:
    """The end transition, and the `on_timeout`/`on_fail` ways out, meeting at one exit."""
    where = loc(node)
    exit = Exit(c.net, where)
    c.net.transition(where, (place,), (exit.target(),), calls=(f"{exec_name}.end",))
    if m is None:
        return exit.target()
    timeout_node = m.get("on_timeout")
    if timeout_node is not None:
        if "timeout" not in m:
            raise fail("`on_timeout:` needs `timeout:`", m.key_node("on_timeout"))
        limit = c.net.get(place).params["timeout"]
        guard = And((Atom(f"timeout_{exec_name}_{limit}"), Not(Atom(f"{exec_name}.finished"))))
        _side_exit(c, place, timeout_node, guard, f"{exec_name}.interrupt", exit)
    fail_node = m.get("on_fail")
    if fail_node is not None:
        guard = And((Atom(f"{exec_name}.failed"), Not(Atom(f"{exec_name}.finished"))))
        _side_exit(c, place, fail_node, guard, f"{exec_name}.fail", exit)
    return exit.target()


def _side_exit(c: Compiler, place: int, steps: yaml.Node, guard: Guard, call: str, exit: Exit) -> None:
    where = loc(steps)
    start = c.net.place("", where)
    c.net.transition(where, (place,), (start,), guard, (call,))
    exit.add(c.steps(steps, start))


# -- executable names and parameters ------------------------------------------------------


def _executable(c: Compiler, m: Map, action_node: yaml.Node) -> tuple[str, dict[str, Any]]:
    """The executable name and the parameters of an `action:` or `sense:` step."""
    action = text(action_node, "the action name")
    check_length(action, action_node)
    if not EXECUTABLE.fullmatch(action):
        raise fail(f"{action!r} is not an action name (letters, digits, _ - + @ #; no dots or blanks)", action_node)
    params_node = m.get("params")
    table = mapping(params_node, "`params:`") if params_node is not None and not is_null(params_node) else None
    _check_declared(c, action, action_node, table, bare=False)
    params = _params(params_node, m)
    name_node = m.get("name")
    if name_node is not None:
        name = text(name_node, "`name:`")
        check_length(name, name_node)
        if not EXECUTABLE.fullmatch(name):
            raise fail(f"executable name {name!r} must be letters, digits, _ - + @ # (no dots or blanks)", name_node)
        return name, params
    parts = [action]
    for key, value in table.items() if table else []:
        if not isinstance(value, yaml.ScalarNode) or is_null(value):
            raise fail(
                f"parameter {key!r} is not a single word, so it cannot be part of the executable"
                " name: give the step a `name:`",
                value,
            )
        word = str(value.value)
        if not PARAM_WORD.fullmatch(word):
            raise fail(
                f"parameter value {word!r} cannot be part of an executable name (letters, digits,"
                " _ - + @ only): give the step a `name:`",
                value,
            )
        parts.append(word)
    name = "_".join(parts)
    check_length(name, action_node)
    return name, params


def _params(node: yaml.Node | None, m: Map) -> dict[str, Any]:
    """`params:` as plain values, with the step's `timeout:` added."""
    params: dict[str, Any] = {}
    if node is not None and not is_null(node):
        params = {key: construct(value) for key, value in mapping(node, "`params:`").items()}
    timeout = m.get("timeout")
    if timeout is not None:
        if "timeout" in params:
            raise fail("`timeout` is given twice (in `params:` and as `timeout:`)", timeout)
        params["timeout"] = seconds(timeout, "`timeout:`")
    return params


def _check_declared(c: Compiler, action: str, node: yaml.Node, params: Map | None, bare: bool) -> None:
    """With `actions:` declared, every action (and its parameter names) must be in it."""
    declared = c.vocabulary.actions
    if declared is None:
        return
    base = action.split("_", 1)[0] if bare and action not in declared else action
    if base not in declared and base not in BUILTIN_ACTIONS:
        raise fail(f"unknown action {action!r}{did_you_mean(action, declared)} (see `actions:`)", node)
    names = declared.get(base)
    if params is None or names is None:
        return
    for key, (key_node, _) in params.entries.items():
        if key not in names:
            raise fail(f"action {base!r} has no parameter {key!r}{did_you_mean(key, names)}", key_node)


def _check_subplan_beside(c: Compiler, name: str, node: yaml.Node) -> None:
    if not c.on_disk:
        return
    if find_subplan_file(c.base, name) is None:
        tried = ", ".join(f"{name}{ext}" for ext in PLAN_EXTENSIONS)
        raise fail(f"no sub-plan {name!r} beside the plan (looked for {tried} in {c.base or '.'})", node)


def _check_file(c: Compiler, ref: Path, node: yaml.Node) -> None:
    if c.on_disk and not (c.base / ref).is_file():
        raise fail(f"no sub-plan file {str(c.base / ref)!r}", node)
