"""Graphviz DOT text for a PetriNet (and its reachability graph), and rendering through `dot`.

No graphviz Python package is needed: `to_dot` builds the text itself, and `render` writes it
as is (.dot/.gv) or pipes it to the `dot` binary (Debian package `graphviz`) for other formats.

Hooks let a plan-level renderer draw action places, calls and guards its own way: each returns
the label text or a dict of extra DOT attributes for one node or arc, merged over the defaults.
Attribute values are escaped here; wrap one in `HTML` to pass a Graphviz HTML-like label as is.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from .net import Arc, PetriNet

if TYPE_CHECKING:
    from .reachability import Reachability

Attrs = Mapping[str, object]
"""DOT attributes of one node, edge or graph; values are turned into strings and escaped."""

_ID = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_TEXT_FORMATS = {".dot", ".gv"}


class HTML(str):
    """An attribute value emitted as a Graphviz HTML-like label `<...>`, without escaping."""


class DotError(RuntimeError):
    """Graphviz failed to render, or is not installed."""


class DotNotFound(DotError):
    """The `dot` binary is not on PATH."""


def escape(text: str) -> str:
    """`text` as the inside of a DOT double-quoted string: backslashes and quotes escaped,
    line breaks as `\\n` (Graphviz's centred line break), other control characters dropped."""
    out = text.replace("\\", "\\\\").replace('"', '\\"')
    out = out.replace("\r\n", "\n").replace("\r", "\n").replace("\n", "\\n")
    return "".join(ch for ch in out if ch >= " " or ch == "\t")


def escape_html(text: str) -> str:
    """`text` made safe inside an `HTML` label (&, <, >, quotes as entities)."""
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;").replace("\n", "<br/>"))


def quote(value: object) -> str:
    """A DOT value: `<...>` for `HTML`, else a double-quoted escaped string."""
    if isinstance(value, HTML):
        return f"<{value}>"
    if isinstance(value, bool):
        value = "true" if value else "false"
    return f'"{escape(str(value))}"'


def attr_list(attrs: Attrs) -> str:
    """` [k="v", ...]` (empty when no attribute); keys must be plain DOT identifiers."""
    if not attrs:
        return ""
    parts = []
    for key, value in attrs.items():
        if not _ID.match(key):
            raise ValueError(f"not a DOT attribute name: {key!r}")
        parts.append(f"{key}={quote(value)}")
    return " [" + ", ".join(parts) + "]"


def tokens_text(n: int) -> str:
    """How a place shows `n` tokens: up to three dots, else the number."""
    return "\u25cf" * n if n <= 3 else str(n)


def to_dot(
    net: PetriNet,
    marking: list[int] | tuple[int, ...] | None = None,
    place_label: Callable[[int], str] | None = None,
    transition_label: Callable[[int], str] | None = None,
    place_style: Callable[[int], Attrs] | None = None,
    transition_style: Callable[[int], Attrs] | None = None,
    arc_style: Callable[[Arc], Attrs] | None = None,
    title: str | None = None,
    graph_attrs: Attrs | None = None,
) -> str:
    """DOT text drawing `net`: places as circles, transitions as bars, arcs with weights > 1.

    `marking` (by place index; default: none shown) puts tokens in the marked places. The label
    hooks get a node index and return its text (default: its id; the tokens are added below the
    place label); the style hooks return extra attributes (`label` among them overrides all).
    Inhibitor arcs end in a circle. Node names in the text are `p<i>` and `t<i>`.
    """
    if marking is not None and len(marking) != net.n_places:
        raise ValueError(f"marking has {len(marking)} entries, the net has {net.n_places} places")
    lines = [f"digraph {quote(net.name)} {{"]
    g: dict[str, object] = {"rankdir": "LR", "fontname": "Helvetica"}
    if title is not None:
        g.update(label=title, labelloc="t")
    g.update(graph_attrs or {})
    lines.append(f"  graph{attr_list(g)};")
    lines.append('  node [fontname="Helvetica", fontsize=10];')
    lines.append('  edge [fontname="Helvetica", fontsize=9];')
    for p, pid in enumerate(net.place_ids):
        text = place_label(p) if place_label else pid
        attrs: dict[str, object] = {"shape": "circle", "width": "0.5", "fixedsize": "false"}
        if marking is not None and marking[p]:
            text = f"{text}\n{tokens_text(marking[p])}" if text else tokens_text(marking[p])
            attrs["penwidth"] = "2"
        attrs["label"] = text
        if place_style:
            attrs.update(place_style(p))
        lines.append(f"  p{p}{attr_list(attrs)};")
    for t, tid in enumerate(net.transition_ids):
        attrs = {"shape": "box", "style": "filled", "fillcolor": "gray85", "height": "0.2",
                 "label": transition_label(t) if transition_label else tid}
        if transition_style:
            attrs.update(transition_style(t))
        lines.append(f"  t{t}{attr_list(attrs)};")
    idx = net.index
    for t in range(net.n_transitions):
        for p, w in idx.pre[t]:
            lines.append(_arc_line(f"p{p}", f"t{t}", Arc(p, t, w, False), arc_style))
        for p, w in idx.inhib[t]:
            lines.append(_arc_line(f"p{p}", f"t{t}", Arc(p, t, w, False, True), arc_style))
        for p, w in idx.post[t]:
            lines.append(_arc_line(f"t{t}", f"p{p}", Arc(p, t, w, True), arc_style))
    lines.append("}")
    return "\n".join(lines) + "\n"


def _arc_line(src: str, dst: str, arc: Arc, arc_style: Callable[[Arc], Attrs] | None) -> str:
    attrs: dict[str, object] = {}
    if arc.weight > 1:
        attrs["label"] = str(arc.weight)
    if arc.inhibitor:
        attrs["arrowhead"] = "odot"
    if arc_style:
        attrs.update(arc_style(arc))
    return f"  {src} -> {dst}{attr_list(attrs)};"


def reachability_to_dot(
    reach: Reachability,
    max_markings: int = 500,
    marking_label: Callable[[int], str] | None = None,
    title: str | None = None,
) -> str:
    """DOT text of a reachability graph (its first `max_markings` markings), edges named by transition.

    The initial marking is drawn bold, deadlocks double-circled; the default marking label lists
    the marked places as `id` or `id:n`.
    """
    net = reach.net
    ids = net.place_ids
    shown = min(len(reach.markings), max_markings)

    def default_label(i: int) -> str:
        m = reach.markings[i]
        return " ".join(ids[p] if n == 1 else f"{ids[p]}:{n}" for p, n in enumerate(m) if n) or "(empty)"

    label = marking_label or default_label
    g: dict[str, object] = {"rankdir": "TB", "fontname": "Helvetica"}
    if title is not None:
        g.update(label=title, labelloc="t")
    lines = [f"digraph {quote(net.name + ' reachability')} {{", f"  graph{attr_list(g)};",
             '  node [shape=box, style=rounded, fontname="Helvetica", fontsize=9];',
             '  edge [fontname="Helvetica", fontsize=8];']
    dead = set(reach.deadlocks)
    for i in range(shown):
        attrs: dict[str, object] = {"label": label(i)}
        if i == 0:
            attrs["penwidth"] = "2"
        if i in dead:
            attrs["peripheries"] = "2"
        if not reach.is_expanded(i):
            attrs["style"] = "rounded,dashed"
        lines.append(f"  m{i}{attr_list(attrs)};")
    tids = net.transition_ids
    for i in range(min(shown, reach.n_expanded)):
        for t, j in reach.successors(i):
            if j < shown:
                lines.append(f"  m{i} -> m{j}{attr_list({'label': tids[t]})};")
    if shown < len(reach.markings):
        lines.append(f"  more{attr_list({'label': f'... {len(reach.markings) - shown} more markings', 'shape': 'plaintext'})};")
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(dot_text: str, out_path: str | Path, fmt: str | None = None, dot_binary: str = "dot",
           timeout: float = 120.0) -> Path:
    """Write `dot_text` to `out_path`: as is for .dot/.gv, else through `dot -T<fmt>` (svg, png, pdf...).

    The format defaults to the file's suffix. Raises DotNotFound when Graphviz is missing and
    DotError when it rejects the text.
    """
    out = Path(out_path)
    suffix = out.suffix.lower()
    if fmt is None and suffix in _TEXT_FORMATS:
        out.write_text(dot_text, encoding="utf-8")
        return out
    fmt = fmt or suffix.lstrip(".")
    if not fmt:
        raise DotError(f"cannot tell the output format of {out}: give it a suffix (.svg, .png, .dot) or fmt=")
    if fmt in {"dot", "gv"}:
        out.write_text(dot_text, encoding="utf-8")
        return out
    exe = shutil.which(dot_binary)
    if exe is None:
        raise DotNotFound(
            f"Graphviz {dot_binary!r} not found on PATH, needed to write {out.name}: install Graphviz "
            "(Debian/Ubuntu: apt-get install graphviz) or write a .dot file instead"
        )
    try:
        proc = subprocess.run([exe, f"-T{fmt}", "-o", str(out)], input=dot_text.encode("utf-8"),
                              capture_output=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired as exc:
        raise DotError(f"Graphviz took longer than {timeout:.0f} s to render {out.name}") from exc
    if proc.returncode != 0:
        err = proc.stderr.decode("utf-8", "replace").strip()
        raise DotError(f"Graphviz failed to render {out.name} (exit {proc.returncode}): {err}")
    return out
