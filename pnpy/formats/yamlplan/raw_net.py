"""The raw form: places, transitions and arcs written out, for what the structured steps
cannot say. Raw labels follow PNP's label rules exactly (`X.exec`, `[guard] X.end`, `goal`).

Raw nodes keep their ids. An arc end names a raw place or transition by id, or a structured
place by its label (`init`, a `label:` of the steps, a choice point's name) or by its whole
label text when one place alone has it (`describeExhibit.exec`, `ended goal`); a `goto:` may
name a raw place: that is how the two forms mix. Raw transitions come after the structured ones in document
order.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import yaml

from pnpy.formats.yamlplan.draft_net import Arc, IRTransition
from pnpy.formats.yamlplan.nodes import (
    Map,
    boolean,
    construct,
    did_you_mean,
    fail,
    integer,
    is_null,
    loc,
    mapping,
    sequence,
    text,
)
from pnpy.formats.yamlplan.syntax import (
    RAW_ARC_KEYS,
    RAW_KEYS,
    RAW_PLACE_KEYS,
    RAW_TRANSITION_KEYS,
)

if TYPE_CHECKING:
    from pnpy.formats.yamlplan.compiler import Compiler


def add_raw(c: Compiler, node: yaml.Node) -> None:
    m = mapping(node, "`raw:`")
    m.check_keys(RAW_KEYS, "`raw:`")
    transitions: dict[str, int] = {}
    seen: dict[str, yaml.Node] = {}
    for item in _items(m, "places"):
        p = mapping(item, "a raw place")
        p.check_keys(RAW_PLACE_KEYS, "a raw place")
        ident = _ident(p, seen)
        label = _label(p)
        marking_node = p.get("marking")
        marking = 0 if marking_node is None else integer(marking_node, "`marking:`")
        params_node = p.get("params")
        params = (
            {}
            if params_node is None or is_null(params_node)
            else {k: construct(v) for k, v in mapping(params_node, "`params:`").items()}
        )
        c.raw_places[ident] = c.net.place(label, loc(item), marking, params=params, fixed_id=ident)
    for item in _items(m, "transitions"):
        t = mapping(item, "a raw transition")
        t.check_keys(RAW_TRANSITION_KEYS, "a raw transition")
        ident = _ident(t, seen)
        c.net.transitions.append(IRTransition(loc(item), raw_label=_label(t), fixed_id=ident))
        transitions[ident] = len(c.net.transitions) - 1
    for item in _items(m, "arcs"):
        _arc(c, item, transitions)


def _items(m: Map, key: str) -> list[yaml.Node]:
    node = m.get(key)
    return [] if node is None or is_null(node) else sequence(node, f"`raw: {key}:`")


def _ident(m: Map, seen: dict[str, yaml.Node]) -> str:
    node = m.require("id", "a raw place or transition")
    ident = text(node, "`id:`")
    if ident in seen:
        raise fail(f"id {ident!r} is used twice in `raw:` (first at line {loc(seen[ident]).line})", node)
    seen[ident] = node
    return ident


def _label(m: Map) -> str:
    node = m.get("label")
    if node is None or is_null(node) or (isinstance(node, yaml.ScalarNode) and not str(node.value).strip()):
        return ""
    return text(node, "`label:`")


def _arc(c: Compiler, item: yaml.Node, transitions: dict[str, int]) -> None:
    if isinstance(item, yaml.SequenceNode):
        ends = sequence(item, "an arc")
        if len(ends) != 2:
            raise fail("an arc written as a list is [FROM, TO]", item)
        source, target, weight, inhibitor = ends[0], ends[1], 1, False
    else:
        a = mapping(item, "an arc")
        a.check_keys(RAW_ARC_KEYS, "an arc")
        source, target = a.require("from", "an arc"), a.require("to", "an arc")
        weight_node, inhibitor_node = a.get("weight"), a.get("inhibitor")
        weight = 1 if weight_node is None else integer(weight_node, "`weight:`", minimum=1)
        inhibitor = False if inhibitor_node is None else boolean(inhibitor_node, "`inhibitor:`")
    src, dst = _end(c, source, transitions), _end(c, target, transitions)
    where = loc(item)
    if src[0] == "place" and dst[0] == "transition":
        c.net.arcs.append(Arc(src[1], dst[1], weight, "inhibit" if inhibitor else "in", where))
    elif src[0] == "transition" and dst[0] == "place":
        if inhibitor:
            raise fail("an inhibitor arc goes from a place to a transition", item)
        c.net.arcs.append(Arc(dst[1], src[1], weight, "out", where))
    else:
        raise fail(f"an arc joins a place and a transition, not two {src[0]}s", item)


def _end(c: Compiler, node: yaml.Node, transitions: dict[str, int]) -> tuple[str, int]:
    name = text(node, "an arc end")
    if name in transitions:
        return "transition", transitions[name]
    place = c.find_target(name)
    if place is not None:
        return "place", place
    same = sorted({c.net.find(i) for i, p in enumerate(c.net.places) if p.label == name})
    if len(same) == 1:
        return "place", same[0]
    if len(same) > 1:
        raise fail(f"arc end {name!r}: {len(same)} places have this label; give one a `label:` step", node)
    known = list(c.raw_places) + list(transitions) + list(c.labels)
    raise fail(
        f"arc end {name!r} is no raw place, raw transition, label or place label{did_you_mean(name, known)}", node
    )
