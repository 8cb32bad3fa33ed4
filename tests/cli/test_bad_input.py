"""Bad plan files: one clear `file:line: message`, a non-zero exit, never a traceback."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.helpers import FIXTURES, run_cli, run_pnpy_process

HEAD = '<?xml version="1.0"?>\n<pnml><net id="n">\n'
TAIL = "</net></pnml>\n"


def net(body: str) -> str:
    return HEAD + body + TAIL


def place(pid: str, label: str = "", marking: str = "0") -> str:
    return (
        f'<place id="{pid}"><name><value>{label}</value></name>'
        f"<initialMarking><value>{marking}</value></initialMarking></place>\n"
    )


def trans(tid: str, label: str = "") -> str:
    return f'<transition id="{tid}"><name><value>{label}</value></name></transition>\n'


def arc(src: str, dst: str, w: str = "1") -> str:
    return f'<arc id="{src}-{dst}" source="{src}" target="{dst}"><inscription><value>{w}</value></inscription></arc>\n'


CASES = {
    "malformed": ("<pnml><net id='n'><place id='p'></net></pnml>", 1, "malformed XML"),
    "not_pnml": ("<?xml version='1.0'?>\n<svg></svg>", 2, "not a PNML document"),
    "no_net": ("<pnml>\n</pnml>", 1, "no <net>"),
    "missing_node": (net(place("p") + trans("t") + arc("p", "ghost")), 5, "no node with id 'ghost'"),
    "bad_weight": (net(place("p") + trans("t") + arc("p", "t", "two")), 5, "arc weight must be an integer"),
    "bad_marking": (net(place("p", "x", "1.5") + trans("t")), 3, "initial marking must be an integer"),
    "duplicate_id": (net(place("p") + place("p")), 4, "duplicate id 'p'"),
    "bad_guard": (net(place("p", "a.exec") + trans("t", "[(xor a b)] a.end") + arc("p", "t")), 4, "does not parse"),
    "unknown_call": (net(place("p", "goto.exec") + trans("t", "goto.kitchen") + arc("p", "t")), 4, "unknown call 'goto.kitchen'"),
    "negative_weight": (net(place("p") + trans("t") + arc("p", "t", "-1")), 5, "must not be negative"),
    "place_to_place": (net(place("p") + place("q") + arc("p", "q")), 5, "must join a place and a transition"),
    "entity_bomb": ('<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY a "aaaa">]>\n<pnml/>', 2, "entity"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_bad_pnml(name: str, tmp_path: Path) -> None:
    text, line, needle = CASES[name]
    path = tmp_path / f"{name}.pnml"
    path.write_text(text)
    res = run_cli("validate", str(path))
    assert res.code == 1
    lines = res.out.strip().splitlines()
    assert len(lines) == 1, res.out
    assert re.match(rf"^{re.escape(str(path))}:{line}(:\d+)?: error: .*{re.escape(needle)}", lines[0]), lines[0]
    assert "Traceback" not in res.out + res.err


def test_empty_and_binary_files(tmp_path: Path) -> None:
    empty = tmp_path / "empty.pnml"
    empty.write_text("  \n")
    binary = tmp_path / "bin.pnml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\x00")
    for path, needle in ((empty, "empty plan file"), (binary, "binary data")):
        res = run_cli("dry-run", str(path))
        assert res.code == 1
        assert res.err.startswith(f"{path}:1:1: ") and needle in res.err


def test_huge_file_is_refused_without_parsing(tmp_path: Path) -> None:
    big = tmp_path / "big.pnml"
    with big.open("wb") as f:
        f.write(b"<pnml><net id='n'>")
        f.write(b"<!-- padding -->" * (50 * 1024 * 1024 // 16))
        f.write(b"</net></pnml>")
    res = run_cli("analyze", str(big))
    assert res.code == 1
    assert "MB limit" in res.err and res.err.startswith(str(big))


def test_subplan_that_includes_itself(tmp_path: Path) -> None:
    a_net = place("p", "init", "1") + place("s", "b.exec") + trans("t", "b.start") + arc("p", "t") + arc("t", "s")
    (tmp_path / "a.pnml").write_text(net(a_net))
    b_net = place("p", "init", "1") + place("s", "a.exec") + trans("t", "a.start") + arc("p", "t") + arc("t", "s")
    (tmp_path / "b.pnml").write_text(net(b_net))
    res = run_cli("validate", str(tmp_path / "a.pnml"))
    assert res.code == 1
    assert "includes itself (a -> b -> a)" in res.out
    assert str(tmp_path / "b.pnml") + ":4:" in res.out


def test_directory_reports_every_bad_file(tmp_path: Path) -> None:
    (tmp_path / "good.pnml").write_text((FIXTURES / "pnml" / "sequence.pnml").read_text())
    (tmp_path / "bad1.pnml").write_text("<pnml>")
    (tmp_path / "bad2.pnml").write_text(net(place("p") + place("p")))
    res = run_cli("validate", str(tmp_path))
    assert res.code == 1
    errors = [line for line in res.out.splitlines() if ": error: " in line]
    assert len(errors) == 2
    assert any("bad1.pnml" in e for e in errors) and any("bad2.pnml" in e for e in errors)


def test_usage_errors_exit_2(tmp_path: Path) -> None:
    assert run_cli("validate").code == 2
    assert run_cli("dry-run", str(FIXTURES / "pnml" / "sequence.pnml"), "--duration", "greet").code == 2
    assert run_cli("dry-run", str(FIXTURES / "pnml" / "sequence.pnml"), "--condition", "a=5-2").code == 2
    assert run_cli("validate", str(tmp_path)).code == 2  # no plan files there


def test_real_process_prints_no_traceback(tmp_path: Path) -> None:
    bad = tmp_path / "bad.pnml"
    bad.write_text(net(place("p") + trans("t") + arc("p", "nowhere")))
    proc = run_pnpy_process("dry-run", str(bad))
    assert proc.returncode == 1
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert proc.stderr.startswith(f"{bad}:5:")
