"""Drawing plans: action places, goal/fail places, calls and guards made easy to read.

Action places are drawn as double circles named after their executable, goal places green
and fail places red; transitions show their guard on one line (default guards in grey
brackets) and their calls below it. The Petri-net drawing itself is `pnpy.petri.dot`.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.plan import Plan
from pnpy.petri.dot import DotError, render, to_dot


def plan_to_dot(plan: Plan, marking: Sequence[int] | None = None) -> str:
    """DOT text for a plan (tokens drawn when `marking` is given)."""
    def place_label(i: int) -> str:
        p = plan.places[i]
        if p.action:
            return p.action
        if p.label.goal or p.label.fail:
            kind = "goal" if p.label.goal else "fail"
            n = p.label.goal or p.label.fail
            text = kind if n == 1 else f"{kind}({n})"
            return f"{p.outcome}\n{text}" if p.outcome and p.outcome != kind else text
        return p.name.strip() or p.id

    def place_style(i: int) -> dict[str, object]:
        p = plan.places[i]
        if p.action:
            color = "lightblue" if p.action not in plan.subplans else "khaki"
            return {"shape": "doublecircle", "style": "filled", "fillcolor": color}
        if p.label.goal:
            return {"style": "filled", "fillcolor": "palegreen"}
        if p.label.fail:
            return {"style": "filled", "fillcolor": "salmon"}
        return {}

    def transition_label(t: int) -> str:
        tr = plan.transitions[t]
        lines = []
        if tr.guard_text:
            lines.append(f"({tr.guard_text})" if tr.default_guard else f"[{tr.guard_text}]")
        lines.extend(str(c) for c in tr.calls)
        extra = [n for n in tr.label.names]
        if not lines and extra:
            lines.extend(extra)
        return "\n".join(lines)

    def transition_style(t: int) -> dict[str, object]:
        tr = plan.transitions[t]
        kinds = {c.kind for c in tr.calls}
        if "interrupt" in kinds or "fail" in kinds:
            return {"fillcolor": "orange"}
        return {}

    title = f"{plan.name} ({plan.source})"
    return to_dot(
        plan.net,
        list(marking) if marking is not None else None,
        place_label=place_label,
        transition_label=transition_label,
        place_style=place_style,
        transition_style=transition_style,
        title=title,
    )


def render_plan(plan: Plan, out_path: str | Path, marking: Sequence[int] | None = None) -> Path:
    """Write the drawing to `.dot`, `.svg` or `.png` (the last two need Graphviz's `dot`)."""
    out = Path(out_path)
    if out.suffix.lower() not in (".dot", ".gv", ".svg", ".png", ".pdf"):
        raise PlanError("render writes .svg, .png, .pdf or .dot files", Location(str(out)))
    try:
        return render(plan_to_dot(plan, marking), out)
    except DotError as exc:
        raise PlanError(str(exc), Location(str(out))) from None
