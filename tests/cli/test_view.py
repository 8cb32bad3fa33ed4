"""``pnpy view LOG`` and ``pnpy run --view``: bad input is one line and a non-zero exit, and both
serve the page until Ctrl-C (real processes, a real server)."""

from __future__ import annotations

import json
import re
import signal
import socket
import subprocess
import sys
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.helpers import FIXTURES, ROOT, run_cli

pytest.importorskip("aiohttp", reason="the viewer needs aiohttp: pip install -e '.[view]'")

TOUR = str(FIXTURES / "run" / "tour.pnml")
BINDINGS = str(FIXTURES / "run" / "tour_bindings.yaml")


@pytest.fixture
def busy_port() -> Iterator[int]:
    """A loopback port something else listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield int(s.getsockname()[1])


@pytest.fixture
def log(tmp_path: Path) -> Path:
    path = tmp_path / "tour.jsonl"
    res = run_cli("run", TOUR, "--actions", BINDINGS, "--virtual-clock", "-q", "--log", str(path))
    assert res.code == 0, res.err
    return path


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1, text
    assert "Traceback" not in text
    return lines[0]


def test_a_missing_log(tmp_path: Path) -> None:
    res = run_cli("view", str(tmp_path / "nope.jsonl"))
    assert res.code == 1
    assert one_line(res.err) == f"{tmp_path / 'nope.jsonl'}: no such file"


def test_a_garbled_log(tmp_path: Path, log: Path) -> None:
    bad = tmp_path / "bad.jsonl"
    bad.write_text(log.read_text().splitlines()[0] + "\n{oops\n")
    res = run_cli("view", str(bad))
    assert res.code == 1
    assert re.fullmatch(rf"{re.escape(str(bad))}:2:2: not JSON \(.*\)", one_line(res.err))


def test_a_port_in_use(log: Path, busy_port: int) -> None:
    res = run_cli("view", str(log), "--port", str(busy_port))
    assert res.code == 2
    assert one_line(res.err) == (
        f"pnpy view: --port {busy_port}: cannot serve on 127.0.0.1:{busy_port}: address already in use"
    )
    assert run_cli("view", str(log), "--port", "70000").code == 2


def test_run_view_on_a_port_in_use_runs_nothing(tmp_path: Path, busy_port: int) -> None:
    out = tmp_path / "run.jsonl"
    res = run_cli("run", TOUR, "--actions", BINDINGS, "--virtual-clock", "--view", str(busy_port), "--log", str(out))
    assert res.code == 2
    assert one_line(res.err).startswith(f"pnpy run: --view {busy_port}: cannot serve on 127.0.0.1:{busy_port}")
    assert res.out == "" and out.read_text() == ""


def serve(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-m", "pnpy.cli", *args], cwd=ROOT, text=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )


def url_from(stream: object, pattern: str) -> str:
    for line in stream:  # type: ignore[attr-defined]
        found = re.search(pattern, line)
        if found:
            return found.group(1)
    raise AssertionError(f"no line matched {pattern!r}")


def get_json(url: str) -> dict[str, object]:
    with urllib.request.urlopen(url, timeout=30) as resp:
        return dict(json.loads(resp.read()))


def stop(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=30)
    return proc.returncode, out, err


def test_view_replays_a_log_until_ctrl_c(log: Path) -> None:
    proc = serve("view", str(log), "--port", "0")
    try:
        url = url_from(proc.stdout, r"at (http://127\.0\.0\.1:\d+/)")
        info = get_json(url + "api/plan")
        assert info["mode"] == "replay" and info["svg"] is True and info["plan"] == "tour"
        last = get_json(url + f"api/frame?at={info['positions']}")
        assert last["result"] == {"result": "goal", "outcome": "goal"}
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_run_view_serves_the_live_run_and_then_its_end(tmp_path: Path) -> None:
    proc = serve("run", TOUR, "--actions", BINDINGS, "--virtual-clock", "--view", "0")
    try:
        url = url_from(proc.stderr, r"live viewer at (http://127\.0\.0\.1:\d+/)")
        assert get_json(url + "api/plan")["mode"] == "live"
        url_from(proc.stderr, r"the run ended; the viewer shows its end at (\S+) until Ctrl-C")
        frame = get_json(url + "api/frame")
        assert frame["result"] == {"result": "goal", "outcome": "goal"} and frame["marking"] == {"ok": 1}
        assert frame["dropped"] == 0 and frame["unseen_steps"] == 0
    finally:
        code, out, err = stop(proc)
    assert code == 0, err
    assert "goal reached: goal" in out


def test_study_view_serves_the_study_and_then_its_end(tmp_path: Path) -> None:
    proc = serve("study", "--out", str(tmp_path / "study"), "--static", "40", "--learning", "40", "--evaluation", "0",
                 "--verification", "0", "--no-figures", "--no-reference", "--quiet", "--view", "0")
    try:
        url = url_from(proc.stderr, r"live viewer at (http://127\.0\.0\.1:\d+/)")
        assert get_json(url + "api/plan")["mode"] == "live"
        url_from(proc.stderr, r"the study ended; the viewer shows its end at (\S+) until Ctrl-C")
        frame = get_json(url + "api/frame")
        study = frame["study"]
        assert isinstance(study, dict) and study["ended"] and study["tours"] == study["total"] == 80
        assert [w["phase"] for w in study["weeks"]] == ["static", "learning"]
        plans = get_json(url + "api/plan")["plans"]
        assert isinstance(plans, list) and frame["plan"] in plans
        drawn = get_json(url + f"api/plan?name={frame['plan']}")
        assert drawn["plan"] == frame["plan"] and drawn["places"]
    finally:
        code, out, err = stop(proc)
    assert code == 0, err
    assert "80 tours in" in out


def test_study_view_on_a_port_in_use_runs_nothing(tmp_path: Path, busy_port: int) -> None:
    out = tmp_path / "study"
    res = run_cli("study", "--out", str(out), "--static", "5", "--learning", "0", "--quiet", "--view", str(busy_port))
    assert res.code == 2
    assert one_line(res.err).startswith(f"pnpy study: --view {busy_port}: cannot serve on 127.0.0.1:{busy_port}")
    assert not out.exists()


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("study")
    res = run_cli("study", "--out", str(out), "--static", "6", "--learning", "6", "--evaluation", "0", "--verification", "0",
                  "--no-figures", "--no-reference", "--quiet")
    assert res.code == 0, res.err
    return out / "episodes.db"


def test_bad_stores_are_one_line_naming_the_file(tmp_path: Path) -> None:
    missing = tmp_path / "nope.db"
    res = run_cli("view", str(missing))
    assert res.code == 1 and one_line(res.err) == f"{missing}: no such episode store"
    text = tmp_path / "notes.db"
    text.write_text("not a database\n")
    res = run_cli("view", str(text))
    assert res.code == 1 and one_line(res.err).startswith(f"{text}: cannot open episode store")
    import sqlite3

    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as conn:
        conn.execute("CREATE TABLE x (a)")
    conn.close()
    res = run_cli("view", str(other))
    assert res.code == 1 and one_line(res.err) == f"{other}: an SQLite database, but not a pnpy episode store"


def test_an_empty_store_is_one_line(tmp_path: Path) -> None:
    from pnpy.learning.store import EpisodeStore

    empty = tmp_path / "empty.db"
    EpisodeStore(empty).close()
    res = run_cli("view", str(empty))
    assert res.code == 1 and one_line(res.err) == f"{empty}: the episode store has no episode"


def test_view_replays_a_store_until_ctrl_c(store: Path) -> None:
    proc = serve("view", str(store), "--port", "0")
    try:
        url = url_from(proc.stdout, r"at (http://127\.0\.0\.1:\d+/)")
        info = get_json(url + "api/plan")
        assert info["mode"] == "replay" and info["svg"] is True and info["plans"]
        frame = get_json(url + "api/frame?at=1")
        episode = frame["episode"]
        assert isinstance(episode, dict) and episode["id"] == 1 and episode["current"] == 1
        assert frame["plan"] in info["plans"]  # type: ignore[operator]
    finally:
        code, _, err = stop(proc)
    assert code == 0, err


def test_run_view_lists_the_learning_sessions_choices(tmp_path: Path) -> None:
    plan, bindings = str(FIXTURES / "run" / "choose.yaml"), str(FIXTURES / "run" / "tour_bindings.yaml")
    store = str(tmp_path / "runs.db")
    assert run_cli("run", plan, "--actions", bindings, "--virtual-clock", "-q", "--store", store).code == 0
    proc = serve("run", plan, "--actions", bindings, "--virtual-clock", "-q", "--store", store, "--policy", "ucbvi",
                 "--view", "0")
    try:
        url = url_from(proc.stderr, r"live viewer at (http://127\.0\.0\.1:\d+/)")
        url_from(proc.stderr, r"the run ended; the viewer shows its end at (\S+) until Ctrl-C")
        choices = get_json(url + "api/frame")["choices"]
        assert isinstance(choices, list) and choices
        for c in choices:
            assert c["policy"] == "ucbvi" and c["taken"] in [o["action"] for o in c["options"]]
            assert all(o["q"] is not None and o["count"] is not None for o in c["options"])
    finally:
        code, _, err = stop(proc)
    assert code in (0, 3), err


def test_control_without_view_is_a_usage_error() -> None:
    res = run_cli("run", TOUR, "--actions", BINDINGS, "--virtual-clock", "--control")
    assert res.code == 2
    assert res.err.strip().splitlines() == ["pnpy run: --control needs --view (it adds buttons to the viewer's page)"]
