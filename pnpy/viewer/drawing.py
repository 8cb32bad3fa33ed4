"""The plan as the page draws it: the SVG `pnpy render` makes, and which node is which.

Graphviz names the nodes of `plan_to_dot`'s text ``p<i>`` and ``t<i>`` (by index) and writes
each name as the ``<title>`` of the node's SVG group; `plan_info` gives the page the ids and
actions of those indices, so it finds a place's drawing by its id.
"""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import Any

from pnpy.core.diagnostics import PlanError
from pnpy.core.levels import LEVEL_BINS
from pnpy.core.plan import Plan
from pnpy.petri.dot import DotError, render
from pnpy.tools.render import plan_to_dot

__all__ = ["load_source_plan", "plan_info", "plan_svg"]


def plan_svg(plan: Plan) -> str | None:
    """The plan's drawing as SVG text (None when Graphviz's ``dot`` is missing or fails)."""
    with tempfile.TemporaryDirectory(prefix="pnpy-view-") as tmp:
        out = Path(tmp) / "plan.svg"
        try:
            render(plan_to_dot(plan), out)
        except DotError:
            return None
        text = out.read_text(encoding="utf-8")
    start = text.find("<svg")
    return text[start:] if start >= 0 else None


def plan_info(plan: Plan | None, name: str | None = None) -> dict[str, Any]:
    """What the page needs to know about the plan (its places and transitions by drawing node)."""
    info: dict[str, Any] = {"levels": {k: list(v) for k, v in LEVEL_BINS.items()}}
    if plan is None:
        return {**info, "plan": name, "source": None, "places": [], "transitions": []}
    places = [
        {"node": f"p{i}", "id": p.id, "action": p.action or None, "goal": bool(p.label.goal), "fail": bool(p.label.fail)}
        for i, p in enumerate(plan.places)
    ]
    transitions = [{"node": f"t{i}", "id": t.id, "label": t.name} for i, t in enumerate(plan.transitions)]
    return {**info, "plan": plan.name, "source": plan.source, "places": places, "transitions": transitions}


def load_source_plan(source: str, name: str | None, near: Path | None = None) -> Plan:
    """The plan a log's `run_started` names: ``source`` (a file, or ``FILE#INSTANCE``), found from
    the working directory or beside ``near``; a template file's instance is picked by ``name``.

    Raises `PlanError` when no candidate loads (the first candidate's error)."""
    from pnpy.formats.loader import load_plan

    candidates = [source]
    if name and "#" not in source:
        candidates.append(f"{source}#{name.split('/')[0]}")
    if near is not None and not Path(source.split("#")[0]).is_absolute():
        candidates += [str(near / c) for c in list(candidates)]
    first: PlanError | None = None
    for candidate in candidates:
        try:
            return load_plan(candidate)
        except PlanError as exc:
            first = first or exc
        except OSError as exc:
            first = first or PlanError(str(exc.strerror or exc))
    assert first is not None
    raise first
