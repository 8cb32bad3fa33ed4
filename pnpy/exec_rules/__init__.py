"""Execution rules (PNPgen's "if C during A do R").

Rules come from `.er` files (`parse_er`), YAML (`parse_rules_node`, `parse_rules_yaml`) or
either by extension (`parse_rules_file`); `weave(builder, rules)` turns them into net
structure before `PlanBuilder.build()`. PNPgen's `.plan` text plans, which may carry rules,
are a file format: `pnpy.formats.textplan.read_text_plan`. See docs/execution-rules.md.
"""

from pnpy.exec_rules.er_format import parse_er
from pnpy.exec_rules.files import parse_rules_file, sidecar_rule_files
from pnpy.exec_rules.model import ActionPattern, Ending, RecoveryAction, Rule
from pnpy.exec_rules.weave import apply_rules, weave, weave_at
from pnpy.exec_rules.yamlrules import parse_rules_node, parse_rules_yaml

__all__ = [
    "ActionPattern",
    "Ending",
    "RecoveryAction",
    "Rule",
    "apply_rules",
    "parse_er",
    "parse_rules_file",
    "parse_rules_node",
    "parse_rules_yaml",
    "sidecar_rule_files",
    "weave",
    "weave_at",
]
