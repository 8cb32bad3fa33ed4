"""PNML in the PNP dialect: reading into a `Plan` and writing one back (docs/semantics.md §7).

The reader is order-independent (arcs may come before their endpoints), reports every
structural mistake with the line it sits on, keeps `graphics` positions, and reads the
`PLAN NAME:` comment. The writer lays out nodes that have no position, so PNP's editor (JARP)
can open what pnpy writes.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from xml.sax.saxutils import escape, quoteattr

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.plan import Plan, PlanBuilder
from pnpy.formats.xmltree import Node, XmlError, parse_xml


def plan_name_from_path(path: str) -> str:
    """The file name up to its first dot (PNP's rule)."""
    return Path(path).name.split(".", 1)[0]


def read_pnml(data: bytes, source: str, strict_calls: bool = True) -> Plan:
    """Parse PNML bytes into a Plan (sub-plans are resolved by the loader)."""
    try:
        root = parse_xml(data)
    except XmlError as exc:
        raise PlanError(exc.message, Location(source, exc.line, exc.column)) from None
    if root.tag != "pnml":
        raise PlanError(f"not a PNML document: the root element is <{root.tag}>, not <pnml>", _loc(source, root))
    net = root.find("net")
    if net is None:
        raise PlanError("PNML document has no <net> element", _loc(source, root))
    nodes = list(_net_children(net))
    name = plan_name_from_path(source)
    builder = PlanBuilder(name, source, strict_calls=strict_calls, any_names=True)
    for node in nodes:
        if node.tag == "comment":
            text = (node.findtext("text/value") or node.findtext("text") or "").strip()
            if text.lower().startswith("plan name:"):
                builder.name = text.split(":", 1)[1].strip() or name
            builder.comments.append((text, _position(node)))
    for node in nodes:
        if node.tag == "place":
            pid = _required_id(node, source)
            value = node.find("initialMarking/value") or node.find("initialMarking/text")
            marking = _integer(value, 0, source, "initial marking")
            builder.add_place(pid, _label(node), marking, _loc(source, node), position=_position(node))
        elif node.tag == "transition":
            tid = _required_id(node, source)
            builder.add_transition(tid, _label(node), _loc(source, node), position=_position(node))
    for node in nodes:
        if node.tag != "arc":
            continue
        loc = _loc(source, node)
        src, dst = node.attrs.get("source"), node.attrs.get("target")
        if not src or not dst:
            raise PlanError("arc without a source or target attribute", loc)
        weight = _integer(node.find("inscription/value") or node.find("inscription/text"), 1, source, "arc weight")
        if weight < 1:
            raise PlanError(f"arc weight must be a positive integer, got {weight}", loc)
        builder.add_arc(src, dst, weight, loc, inhibitor=_is_inhibitor(node))
    return builder.build()


def _net_children(net: Node) -> Iterator[Node]:
    """Places, transitions, arcs and comments, also inside PNML `page` elements."""
    for child in net.children:
        if child.tag == "page":
            yield from _net_children(child)
        else:
            yield child


def _loc(source: str, node: Node) -> Location:
    return Location(source, node.line, node.column)


def _required_id(node: Node, source: str) -> str:
    pid = node.attrs.get("id")
    if not pid:
        raise PlanError(f"<{node.tag}> without an id attribute", _loc(source, node))
    return pid


def _label(node: Node) -> str:
    return node.findtext("name/value") or node.findtext("name/text") or ""


def _integer(node: Node | None, default: int, source: str, what: str) -> int:
    """Read PNML integers, accepting PNP's `Default,2` form."""
    if node is None or not node.text.strip():
        return default
    text = node.text.strip().rsplit(",", 1)[-1].strip()
    try:
        value = int(text)
    except ValueError:
        raise PlanError(f"{what} must be an integer, got {node.text.strip()!r}", _loc(source, node)) from None
    if value < 0:
        raise PlanError(f"{what} must not be negative, got {value}", _loc(source, node))
    return value


def _is_inhibitor(node: Node) -> bool:
    kind = node.attrs.get("type", "")
    type_node = node.find("type")
    if type_node is not None:
        kind = type_node.attrs.get("value", type_node.text) or kind
    return kind.strip().lower() == "inhibitor"


def _position(node: Node) -> tuple[float, float] | None:
    pos = node.find("graphics/position")
    if pos is None:
        return None
    try:
        return float(pos.attrs.get("x", "0")), float(pos.attrs.get("y", "0"))
    except ValueError:
        return None


# -- writing ------------------------------------------------------------------------------


def write_pnml(plan: Plan) -> str:
    """PNML text for a plan, with graphics positions (kept, or laid out)."""
    positions = layout_positions(plan)
    net = plan.net
    out = ['<?xml version="1.0" encoding="UTF-8"?>', "<pnml>", '  <net id="n1" type="PTNet">']
    out.append(f"    <name><value>{escape(plan.name)}</value></name>")
    for place in plan.places:
        x, y = positions[("p", place.index)]
        out.append(f"    <place id={quoteattr(place.id)}>")
        out.append(_graphics(x, y, 32, 32, indent=6))
        out.append(f"      <name><value>{escape(place.name)}</value></name>")
        out.append(f"      <initialMarking><value>{net.initial[place.index]}</value></initialMarking>")
        out.append("    </place>")
    for tr in plan.transitions:
        x, y = positions[("t", tr.index)]
        out.append(f"    <transition id={quoteattr(tr.id)}>")
        out.append(_graphics(x, y, 8, 32, indent=6))
        out.append(f"      <name><value>{escape(tr.name)}</value></name>")
        out.append("    </transition>")
    for i, arc in enumerate(net.arcs):
        place_id = net.place_ids[arc.place]
        tr_id = net.transition_ids[arc.transition]
        src, dst = (tr_id, place_id) if arc.output else (place_id, tr_id)
        kind = ' type="inhibitor"' if arc.inhibitor else ""
        out.append(f"    <arc id=\"a{i + 1}\" source={quoteattr(src)} target={quoteattr(dst)}{kind}>")
        out.append(f"      <inscription><value>{arc.weight}</value></inscription>")
        out.append("    </arc>")
    comments = list(plan.comments)
    if not any(text.lower().startswith("plan name:") for text, _ in comments):
        comments.insert(0, (f"PLAN NAME: {plan.name}", None))
    for i, (text, pos) in enumerate(comments):
        x, y = pos if pos is not None else (20.0, 20.0 + 20 * i)
        out.append(f'    <comment id="c{i + 1}">')
        out.append(_graphics(x, y, 8 * len(text) + 8, 13, indent=6))
        out.append(f"      <text><value>{escape(text)}</value></text>")
        out.append("    </comment>")
    out.append("  </net>")
    out.append("</pnml>")
    return "\n".join(out) + "\n"


def _graphics(x: float, y: float, w: float, h: float, indent: int) -> str:
    pad = " " * indent
    return (
        f"{pad}<graphics>\n{pad}  <position x=\"{_num(x)}\" y=\"{_num(y)}\" />\n"
        f"{pad}  <size width=\"{_num(w)}\" height=\"{_num(h)}\" />\n{pad}</graphics>"
    )


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:.1f}"


def layout_positions(plan: Plan) -> dict[tuple[str, int], tuple[float, float]]:
    """Positions for every node: the ones read from the file, the others in layers.

    Nodes without a position are placed by breadth-first distance from the initially
    marked places (one row per layer, left to right in document order), below any node that
    already has one, so a YAML plan written as PNML opens readably in JARP.
    """
    net = plan.net
    positions: dict[tuple[str, int], tuple[float, float]] = {}
    for p in plan.places:
        if p.position is not None:
            positions[("p", p.index)] = p.position
    for t in plan.transitions:
        if t.position is not None:
            positions[("t", t.index)] = t.position
    missing = [("p", p.index) for p in plan.places if ("p", p.index) not in positions] + [
        ("t", t.index) for t in plan.transitions if ("t", t.index) not in positions
    ]
    if not missing:
        return positions
    succ: dict[tuple[str, int], list[tuple[str, int]]] = {}
    for arc in net.arcs:
        pk, tk = ("p", arc.place), ("t", arc.transition)
        a, b = (tk, pk) if arc.output else (pk, tk)
        succ.setdefault(a, []).append(b)
    depth: dict[tuple[str, int], int] = {}
    frontier = [("p", i) for i, m in enumerate(net.initial) if m > 0] or ([("p", 0)] if plan.places else [])
    for node in frontier:
        depth[node] = 0
    while frontier:
        nxt = []
        for node in frontier:
            for s in succ.get(node, []):
                if s not in depth:
                    depth[s] = depth[node] + 1
                    nxt.append(s)
        frontier = nxt
    base_y = max((y for _, y in positions.values()), default=0.0) + (80.0 if positions else 40.0)
    unreached = max(depth.values(), default=0) + 1
    rows: dict[int, int] = {}
    for node in missing:
        d = depth.get(node, unreached)
        col = rows.get(d, 0)
        rows[d] = col + 1
        positions[node] = (60.0 + 110.0 * col, base_y + 70.0 * d)
    return positions
