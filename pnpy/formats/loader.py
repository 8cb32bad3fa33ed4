"""Loading plan files of any supported format, with their sub-plans.

`load_plan(path)` reads the file (refusing binary data and files over a size limit), picks the
reader by extension, and resolves sub-plans: an action place `S.exec` is a sub-plan when a
plan file named `S` (any supported extension) lies beside the parent. A sub-plan that
includes itself, directly or through others, is an error naming the cycle.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError, display_path
from pnpy.core.plan import Plan
from pnpy.formats.files import (
    PLAN_EXTENSIONS,
    find_subplan_file,
    is_file,
    plan_file_names,
    read_plan_bytes,
    split_instance,
)

Reader = Callable[[bytes, str], Plan]


def _reader(suffix: str) -> Reader:
    """The reader for a file extension, imported only when needed."""
    modules = {
        ".pnml": ("pnpy.formats.pnml", "read_pnml"),
        ".yaml": ("pnpy.formats.yamlplan", "read_yaml_plan"),
        ".yml": ("pnpy.formats.yamlplan", "read_yaml_plan"),
        ".plan": ("pnpy.formats.textplan", "read_text_plan"),
    }
    module, func = modules[suffix]
    reader: Reader = getattr(importlib.import_module(module), func)
    return reader


def load_plan(path: str | Path, resolve_subplans: bool = True, _stack: tuple[str, ...] = ()) -> Plan:
    """Load a plan file (`FILE.yaml#INSTANCE` picks a template instance) and, recursively,
    the sub-plans it refers to."""
    path, instance = split_instance(path)
    shown = display_path(path)
    suffix = path.suffix.lower()
    if suffix not in PLAN_EXTENSIONS:
        raise PlanError(
            f"unknown plan format {suffix or '(no extension)'!r}; expected one of {', '.join(PLAN_EXTENSIONS)}",
            Location(shown),
        )
    data = read_plan_bytes(path)
    source = f"{shown}#{instance}" if instance else shown
    plan = _reader(suffix)(data, source)
    if resolve_subplans:
        attach_subplans(plan, path, _stack + (_key(path, instance),))
    return plan


def _key(path: Path, instance: str | None) -> str:
    """Identity of a plan for cycle detection: the file and the template instance."""
    return f"{path.resolve()}#{instance}" if instance else str(path.resolve())


def attach_subplans(plan: Plan, path: Path, stack: tuple[str, ...]) -> None:
    """Resolve every action place of `plan` that names a plan file: one given explicitly by
    the plan (`plan.meta.subplan_files`, relative to it), else one beside `path`."""
    directory = path.parent
    explicit = plan.meta.subplan_files
    listing = plan_file_names(directory)
    for place in plan.places:
        action = place.action
        if not action or action in plan.subplans:
            continue
        if action in explicit:
            target, instance = split_instance(directory / str(explicit[action]))
            if not is_file(target):
                raise PlanError(f"sub-plan file {explicit[action]!r} not found", place.location)
        else:
            found = find_subplan_file(directory, action, listing)
            if found is None:
                continue
            target, instance = found, None
        key = _key(target, instance)
        if key in stack:
            chain = " -> ".join(_stem(k) for k in stack + (key,))
            raise PlanError(f"sub-plan {action!r} includes itself ({chain})", place.location)
        spec = f"{target}#{instance}" if instance else target
        plan.subplans[action] = load_plan(spec, True, stack)


def _stem(key: str) -> str:
    file, _, instance = key.partition("#")
    stem = Path(file).stem
    return f"{stem}#{instance}" if instance else stem


def load_plans(path: str | Path) -> list[Plan]:
    """Every plan a file defines: one, or one per instance of a YAML template file."""
    if Path(split_instance(path)[0]).suffix.lower() not in (".yaml", ".yml"):
        return [load_plan(path)]
    from pnpy.formats.yamlplan import read_yaml_plans

    path, instance = split_instance(path)
    if instance:
        return [load_plan(f"{path}#{instance}")]
    plans = read_yaml_plans(read_plan_bytes(path), display_path(path))
    for plan in plans:
        attach_subplans(plan, path, (_key(path, None),))
    return plans
