"""The YAML plan language: plans written by hand, compiled into PNP nets.

A YAML plan is compiled through `PlanBuilder` into the same kind of net a PNML file gives,
so validate, analyze, render and dry-run treat both alike. The language is described in
docs/plan-language.md, its JSON Schema is docs/plan-schema.json.

- `read_yaml_plan(data, source)`: the plan in a file. For a template (a file with
  `instances:`), `source` names the instance as `FILE#NAME` unless there is only one.
- `read_yaml_plans(data, source)`: every plan a file defines (one per instance).
- `yaml_plan_instances(data, source)`: the instance names of a template ([] for a plain plan).
"""

from __future__ import annotations

from pnpy.core.plan import Plan
from pnpy.formats.yamlplan.document import compile_plans, instances_of, split_source

__all__ = ["read_yaml_plan", "read_yaml_plans", "split_source", "yaml_plan_instances"]


def read_yaml_plan(data: bytes, source: str) -> Plan:
    """The one plan `data` defines (`source` may end in `#instance` to pick one)."""
    return compile_plans(data, source)[0]


def read_yaml_plans(data: bytes, source: str) -> list[Plan]:
    """Every plan `data` defines: one per instance of a template, else just the one."""
    return compile_plans(data, source, every=True)


def yaml_plan_instances(data: bytes, source: str) -> list[str]:
    """The instance names of a template, in file order; [] when the file is a plain plan."""
    _, found = instances_of(data, source)
    return [i.name for i in found if i.name is not None]
