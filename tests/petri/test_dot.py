"""DOT text of nets: escaping, tokens, hooks, and rendering through Graphviz when it is installed."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest

from pnpy.petri.dot import HTML, DotError, DotNotFound, escape, escape_html, reachability_to_dot, render, to_dot
from pnpy.petri.net import PetriNet
from pnpy.petri.reachability import explore
from tests.helpers.petri_strategies import net_of

HAVE_DOT = shutil.which("dot") is not None
needs_dot = pytest.mark.skipif(not HAVE_DOT, reason="Graphviz 'dot' is not installed")

NASTY = 'say "hi" <b> & a\\b\nnext {x|y}'


def sample_net() -> PetriNet:
    net = net_of({"init": 1, "goto.exec": 0, "done": 0},
                 [("init", "start"), ("start", "goto.exec"), ("goto.exec", "end", 2), ("end", "done"),
                  ("done", "end", 1, True)],
                 ["start", "end"])
    net.name = 'plan "one"'
    return net


def dot_parses(text: str) -> None:
    proc = subprocess.run(["dot", "-Tsvg"], input=text.encode(), capture_output=True, timeout=60)
    assert proc.returncode == 0, proc.stderr.decode()
    assert b"<svg" in proc.stdout


def test_escape() -> None:
    assert escape('a"b') == 'a\\"b'
    assert escape("a\\b") == "a\\\\b"
    assert escape("one\ntwo\r\nthree") == "one\\ntwo\\nthree"
    assert escape("bell\x07") == "bell"
    assert escape("<x>") == "<x>"  # literal inside a quoted string
    assert escape_html("<a & b>\n") == "&lt;a &amp; b&gt;<br/>"


def test_structure_and_defaults() -> None:
    text = to_dot(sample_net())
    assert text.startswith('digraph "plan \\"one\\"" {')
    assert 'p1 [shape="circle", width="0.5", fixedsize="false", label="goto.exec"];' in text
    assert "t0 [shape=\"box\"" in text and 'label="start"' in text
    assert "p0 -> t0;" in text and "t0 -> p1;" in text
    assert 'p1 -> t1 [label="2"];' in text  # weights above one are written
    assert 'p2 -> t1 [arrowhead="odot"];' in text  # inhibitor
    assert text.count("->") == 5


def test_tokens_in_marked_places() -> None:
    net = sample_net()
    text = to_dot(net, marking=(1, 5, 0))
    assert 'label="init\\n\u25cf"' in text
    assert 'label="goto.exec\\n5"' in text
    assert text.count('penwidth="2"') == 2
    assert "\u25cf" not in to_dot(net)  # no marking given: nothing drawn
    with pytest.raises(ValueError, match="3 places"):
        to_dot(net, marking=(1,))


def test_hooks_and_title() -> None:
    net = sample_net()
    text = to_dot(
        net,
        place_label=lambda p: net.place_ids[p].upper(),
        transition_label=lambda t: f"[guard] {net.transition_ids[t]}",
        place_style=lambda p: {"shape": "doublecircle"} if net.place_ids[p].endswith(".exec") else {},
        transition_style=lambda t: {"fillcolor": "gold"} if t == 1 else {},
        arc_style=lambda arc: {"color": "red"} if arc.inhibitor else {},
        title="My <plan>",
    )
    assert 'label="GOTO.EXEC"' in text and 'shape="doublecircle"' in text
    assert 'label="[guard] end"' in text and 'fillcolor="gold"' in text
    assert 'p2 -> t1 [arrowhead="odot", color="red"];' in text
    assert 'label="My <plan>", labelloc="t"' in text


def test_html_labels_pass_through_and_bad_keys_are_refused() -> None:
    net = sample_net()
    text = to_dot(net, transition_style=lambda t: {"label": HTML(f"<b>{escape_html('a<b')}</b>")})
    assert "label=<<b>a&lt;b</b>>" in text
    with pytest.raises(ValueError, match="not a DOT attribute name"):
        to_dot(net, place_style=lambda p: {"bad key": 1})


def test_nasty_ids_are_escaped() -> None:
    net = net_of({NASTY: 2}, [(NASTY, "t\\")], ["t\\"])
    text = to_dot(net, marking=(2,), title=NASTY)
    assert 'say \\"hi\\" <b> & a\\\\b\\nnext {x|y}\\n\u25cf\u25cf' in text
    assert "\n" not in text.split("p0 [", 1)[1].split("];", 1)[0]  # one line per node


@needs_dot
def test_dot_output_parses() -> None:
    net = net_of({NASTY: 2, "q": 0}, [(NASTY, "t\\"), ("t\\", "q", 3), ("q", "t\\", 1, True)], ["t\\"])
    net.name = NASTY
    dot_parses(to_dot(net, marking=(2, 0), title=NASTY,
                      transition_style=lambda t: {"label": HTML(escape_html(NASTY))}))
    dot_parses(to_dot(sample_net(), marking=(0, 0, 7)))


@needs_dot
def test_reachability_graph_parses() -> None:
    r = explore(sample_net())
    text = reachability_to_dot(r, title="reach")
    assert "m0 [" in text and 'label="start"' in text
    dot_parses(text)
    small = reachability_to_dot(r, max_markings=1)
    assert "more markings" in small and "m1 [" not in small
    dot_parses(small)


def test_render_dot_text_needs_no_graphviz(tmp_path: Path) -> None:
    text = to_dot(sample_net())
    out = render(text, tmp_path / "net.dot", dot_binary="no-such-dot-binary")
    assert out.read_text() == text
    assert render(text, tmp_path / "net.gv").read_text() == text


def test_render_without_graphviz_says_how_to_get_it(tmp_path: Path) -> None:
    with pytest.raises(DotNotFound, match="apt-get install graphviz"):
        render(to_dot(sample_net()), tmp_path / "net.svg", dot_binary="no-such-dot-binary")
    with pytest.raises(DotError, match="output format"):
        render("digraph {}", tmp_path / "net")


@needs_dot
def test_render_svg_and_png(tmp_path: Path) -> None:
    text = to_dot(sample_net(), marking=(1, 0, 0))
    assert b"<svg" in render(text, tmp_path / "net.svg").read_bytes()
    assert render(text, tmp_path / "net.png").read_bytes().startswith(b"\x89PNG")


@needs_dot
def test_render_reports_graphviz_errors(tmp_path: Path) -> None:
    with pytest.raises(DotError, match="failed to render"):
        render("digraph { a -> }", tmp_path / "bad.svg")
