"""Tests of the SQLite episode store, on real files and real processes."""

from __future__ import annotations

import csv
import hashlib
import math
import os
import select
import signal
import sqlite3
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pnpy.learning.store import (
    ActionEngagement,
    Episode,
    EpisodeStore,
    Step,
    StoreError,
    Transition,
)
from pnpy.learning.store import episodes as store_module
from pnpy.learning.store import schema as store_schema
from tests.helpers import ROOT

REPO_ROOT = ROOT

# The version-1 layout as it was published, written by hand (not by the code
# under test) so that the migration is checked against a real old file.
V1_SCRIPT = """
PRAGMA application_id = 1886285945;
CREATE TABLE episodes (
    id INTEGER PRIMARY KEY AUTOINCREMENT, plan TEXT NOT NULL, policy TEXT NOT NULL,
    started_at REAL NOT NULL, ended_at REAL, outcome TEXT);
CREATE TABLE steps (
    episode_id INTEGER NOT NULL REFERENCES episodes(id), h INTEGER NOT NULL CHECK (h >= 0),
    state TEXT NOT NULL, action TEXT NOT NULL, next_state TEXT NOT NULL,
    reward REAL NOT NULL, t REAL NOT NULL, PRIMARY KEY (episode_id, h));
CREATE TABLE settings (key TEXT PRIMARY KEY, value TEXT NOT NULL);
INSERT INTO episodes VALUES (1, 'art', 'static', 100.0, 160.0, 'goal');
INSERT INTO episodes VALUES (2, 'tools', 'ucbvi', 200.0, NULL, NULL);
INSERT INTO steps VALUES (1, 0, 's0', 'describeTour', 's1', 0.4, 110.0);
INSERT INTO steps VALUES (1, 1, 's1', 'gotoExhibit', 's2', 0.8, 130.0);
INSERT INTO steps VALUES (2, 0, 'u0', 'describeTour', 'u1', 0.1, 205.0);
INSERT INTO settings VALUES ('sigma', '20');
PRAGMA user_version = 1;
"""


def make_v1(path: Path, extra_sql: str = "") -> None:
    """Write a version-1 store file with raw sqlite3 (rollback journal, as old files were)."""
    conn = sqlite3.connect(path)
    conn.executescript(V1_SCRIPT + extra_sql)
    conn.close()


def digest(path: Path) -> str:
    """SHA-256 of a file's bytes."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


def fill(store: EpisodeStore) -> dict[str, int]:
    """Record a small museum day: one finished tour, one stopped, one still running."""
    a = store.begin_episode("art", "static", 10.0, meta={"visitors": 2, "tag": "morning"})
    store.record_step(a, 0, "v000000|art|none|-|none", "describeTour", "s1", 0.5, "static", 11.0)
    store.record_step(a, 1, "s1", "gotoExhibit", "s2", 0.75, "static", 12.5)
    store.record_action_engagement(a, "describeTour", "entrance", 10.0, 11.0, 0.5, 4, "MEDIUM")
    store.record_action_engagement(a, "gotoExhibit", "hall-1", 11.0, 12.5, None, 0, None)
    store.end_episode(a, "goal", 13.0)
    b = store.begin_episode("tools", "ucbvi", 20.0)
    store.record_step(b, 0, "t0", "describeTour", "t1", 0.9, "ucbvi", 21.0)
    store.record_action_engagement(b, "describeTour", "entrance", 20.0, 21.0, 0.9, 2, "HIGH")
    store.end_episode(b, "stopped", 22.0)
    c = store.begin_episode("art", "ucbvi", 30.0)
    store.record_step(c, 0, "c0", "describeMoreExhibit", "c1", 0.2, "static", 31.0)
    store.set_setting("sigma", 20)
    store.set_setting("H", 12)
    store.set_setting("levels", {"LOW": [0, 0.333], "names": ["a", None]})
    return {"a": a, "b": b, "c": c}


def test_round_trip_of_everything(tmp_path: Path) -> None:
    path = tmp_path / "museum.db"
    with EpisodeStore(path) as store:
        ids = fill(store)
        assert store.schema_version == store_schema.CURRENT_VERSION
        assert store.episode(ids["a"]) == Episode(
            ids["a"], "art", "static", 10.0, 13.0, "goal", {"visitors": 2, "tag": "morning"}
        )
        assert store.episode(ids["c"]).outcome is None  # still running, this store is open

    # Everything comes back after a reopen (the running episode is now aborted).
    with EpisodeStore(path) as store:
        assert store.aborted_on_open == (ids["c"],)
        eps = store.episodes()
        assert [e.id for e in eps] == [ids["a"], ids["b"], ids["c"]]
        assert [e.outcome for e in eps] == ["goal", "stopped", "aborted"]
        assert eps[1] == Episode(ids["b"], "tools", "ucbvi", 20.0, 22.0, "stopped", {})
        assert eps[2].ended_at == 31.0  # last time the run was known alive

        assert [e.id for e in store.episodes(plan="art")] == [ids["a"], ids["c"]]
        assert [e.id for e in store.episodes(policy="ucbvi")] == [ids["b"], ids["c"]]
        assert [e.id for e in store.episodes(completed_only=True)] == [ids["a"], ids["b"]]
        assert [e.id for e in store.episodes(plan="art", completed_only=True)] == [ids["a"]]
        assert store.count_episodes() == 3
        assert store.count_episodes(plan="art") == 2
        assert store.count_episodes(completed_only=True) == 2
        assert store.count_episodes(plan="religion") == 0

        assert list(store.steps(ids["a"])) == [
            Step(ids["a"], 0, "v000000|art|none|-|none", "describeTour", "s1", 0.5, "static", 11.0),
            Step(ids["a"], 1, "s1", "gotoExhibit", "s2", 0.75, "static", 12.5),
        ]
        all_steps = list(store.steps())
        assert [(s.episode_id, s.h) for s in all_steps] == [
            (ids["a"], 0),
            (ids["a"], 1),
            (ids["b"], 0),
            (ids["c"], 0),
        ]
        assert all_steps[-1].policy == "static"  # the step's own policy, not the episode's

        assert list(store.transitions()) == [
            Transition(0, "v000000|art|none|-|none", "describeTour", 0.5, "s1"),
            Transition(1, "s1", "gotoExhibit", 0.75, "s2"),
            Transition(0, "t0", "describeTour", 0.9, "t1"),
            Transition(0, "c0", "describeMoreExhibit", 0.2, "c1"),
        ]
        assert [t.state for t in store.transitions(plan="art", completed_only=True)] == [
            "v000000|art|none|-|none",
            "s1",
        ]
        h, state, action, reward, next_state = next(store.transitions(policy="ucbvi"))
        assert (h, state, action, reward, next_state) == (0, "t0", "describeTour", 0.9, "t1")

        assert list(store.action_engagement(ids["a"])) == [
            ActionEngagement(ids["a"], 0, "describeTour", "entrance", 10.0, 11.0, 0.5, 4, "MEDIUM"),
            ActionEngagement(ids["a"], 1, "gotoExhibit", "hall-1", 11.0, 12.5, None, 0, None),
        ]
        assert [(r.episode_id, r.seq) for r in store.action_engagement()] == [
            (ids["a"], 0),
            (ids["a"], 1),
            (ids["b"], 0),
        ]
        assert store.settings() == {
            "H": 12,
            "levels": {"LOW": [0, 0.333], "names": ["a", None]},
            "sigma": 20,
        }
        assert store.get_setting("sigma") == 20
        assert store.get_setting("missing") is None
        assert store.get_setting("missing", 3.5) == 3.5
        store.set_setting("sigma", 5.0)
        assert store.get_setting("sigma") == 5.0
        assert store.check() == []


def test_iterators_page_across_batches(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(store_module, "_BATCH", 3)
    with EpisodeStore(tmp_path / "s.db") as store:
        expected = []
        for e in range(4):
            ep = store.begin_episode("art", "static", float(e))
            for h in range(e + 2):  # 2..5 steps: batches split inside and between episodes
                store.record_step(ep, h, f"{e}:{h}", "a", "n", 0.1, "static", 1.0)
                expected.append((ep, h))
            store.record_action_engagement(ep, "a", "p", 0.0, 1.0, 0.5, 1, "MEDIUM")
            store.end_episode(ep, "goal", 9.0)
        assert [(s.episode_id, s.h) for s in store.steps()] == expected
        assert [t.state for t in store.transitions()] == [f"{e - 1}:{h}" for e, h in expected]
        assert len(list(store.action_engagement())) == 4
        assert [s.h for s in store.steps(3)] == [0, 1, 2, 3]


def test_export_csv_writes_one_file_per_table(tmp_path: Path) -> None:
    with EpisodeStore(tmp_path / "m.db") as store:
        ids = fill(store)
        paths = store.export_csv(tmp_path / "csv" / "nested")
    assert [p.name for p in paths] == ["episodes.csv", "steps.csv", "action_engagement.csv", "settings.csv"]
    assert all(p.parent == tmp_path / "csv" / "nested" for p in paths)
    assert sorted(os.listdir(paths[0].parent)) == sorted(p.name for p in paths)  # no partial files

    def rows(name: str) -> list[dict[str, str]]:
        with (tmp_path / "csv" / "nested" / name).open(newline="", encoding="utf-8") as fh:
            return list(csv.DictReader(fh))

    episodes = rows("episodes.csv")
    assert list(episodes[0]) == list(store_schema.TABLE_COLUMNS["episodes"])
    assert [(e["id"], e["plan"], e["policy"], e["outcome"]) for e in episodes] == [
        (str(ids["a"]), "art", "static", "goal"),
        (str(ids["b"]), "tools", "ucbvi", "stopped"),
        (str(ids["c"]), "art", "ucbvi", ""),  # NULL is an empty field
    ]
    assert float(episodes[0]["ended_at"]) == 13.0 and episodes[2]["ended_at"] == ""
    assert episodes[0]["meta"] == '{"tag": "morning", "visitors": 2}'

    steps = rows("steps.csv")
    assert list(steps[0]) == ["episode_id", "h", "state", "action", "next_state", "reward", "policy", "t"]
    assert steps[1] == {
        "episode_id": str(ids["a"]),
        "h": "1",
        "state": "s1",
        "action": "gotoExhibit",
        "next_state": "s2",
        "reward": "0.75",
        "policy": "static",
        "t": "12.5",
    }
    assert len(steps) == 4

    engagement = rows("action_engagement.csv")
    assert [(r["seq"], r["mean"], r["count"], r["level"]) for r in engagement] == [
        ("0", "0.5", "4", "MEDIUM"),
        ("1", "", "0", ""),
        ("0", "0.9", "2", "HIGH"),
    ]
    assert {r["key"]: r["value"] for r in rows("settings.csv")}["sigma"] == "20"

    # Re-exporting replaces the files rather than appending.
    with EpisodeStore(tmp_path / "m.db", read_only=True) as reader:
        reader.export_csv(tmp_path / "csv" / "nested")
    assert len(rows("steps.csv")) == 4


awkward_text = st.text(
    alphabet=st.characters(blacklist_categories=("Cs",), blacklist_characters="\x00"), max_size=40
)


@settings(max_examples=25, deadline=None)
@given(state=awkward_text, next_state=awkward_text, action=awkward_text, reward=st.floats(-1e9, 1e9))
def test_state_keys_are_opaque_through_store_and_csv(
    tmp_path_factory: pytest.TempPathFactory, state: str, next_state: str, action: str, reward: float
) -> None:
    folder = tmp_path_factory.mktemp("keys")
    with EpisodeStore(folder / "k.db") as store:
        ep = store.begin_episode("art", "static", 0.0)
        store.record_step(ep, 0, state, action, next_state, reward, "static", 1.0)
        assert list(store.transitions()) == [(0, state, action, reward, next_state)]
        (steps_csv,) = [p for p in store.export_csv(folder / "out") if p.name == "steps.csv"]
    with steps_csv.open(newline="", encoding="utf-8") as fh:
        (row,) = list(csv.DictReader(fh))
    assert (row["state"], row["action"], row["next_state"]) == (state, action, next_state)
    assert float(row["reward"]) == reward


def test_migrates_a_version_1_file_and_keeps_its_data(tmp_path: Path) -> None:
    path = tmp_path / "old.db"
    make_v1(path)
    with EpisodeStore(path) as store:
        assert store.schema_version == store_schema.CURRENT_VERSION == 2
        assert store.aborted_on_open == (2,)  # v1 had no writer record: its open run is dead
        assert [(e.id, e.outcome, e.ended_at, e.meta) for e in store.episodes()] == [
            (1, "goal", 160.0, {}),
            (2, "aborted", 205.0, {}),
        ]
        assert list(store.steps()) == [
            Step(1, 0, "s0", "describeTour", "s1", 0.4, "static", 110.0),  # policy backfilled
            Step(1, 1, "s1", "gotoExhibit", "s2", 0.8, "static", 130.0),
            Step(2, 0, "u0", "describeTour", "u1", 0.1, "ucbvi", 205.0),
        ]
        assert store.settings() == {"sigma": 20}
        # The new tables work, and ids continue after the old ones.
        ep = store.begin_episode("art", "ucbvi", 300.0, meta={"k": 1})
        assert ep == 3
        assert store.record_action_engagement(ep, "a", "p", 300.0, 301.0, 0.2, 3, "LOW") == 0
    conn = sqlite3.connect(path)
    try:
        assert conn.execute("PRAGMA user_version").fetchone()[0] == 2
        assert conn.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    finally:
        conn.close()


def test_failed_migration_leaves_the_file_untouched(tmp_path: Path) -> None:
    path = tmp_path / "old.db"
    # A table in the way makes migration 2 fail half-way through.
    make_v1(path, "CREATE TABLE action_engagement (x);")
    with pytest.raises(StoreError, match="old.db"):
        EpisodeStore(path)
    conn = sqlite3.connect(path)
    try:
        assert conn.execute("PRAGMA user_version").fetchone()[0] == 1
        columns = [row[1] for row in conn.execute("PRAGMA table_info(episodes)")]
        assert columns == ["id", "plan", "policy", "started_at", "ended_at", "outcome"]
        assert conn.execute("SELECT outcome FROM episodes WHERE id = 2").fetchone() == (None,)
    finally:
        conn.close()


def test_migrations_are_numbered_in_order() -> None:
    versions = [m.version for m in store_schema.MIGRATIONS]
    assert versions == list(range(1, len(versions) + 1))
    assert store_schema.CURRENT_VERSION == versions[-1]
    assert store_schema.pending(1) == store_schema.MIGRATIONS[1:]


@pytest.mark.parametrize("read_only", [False, True])
def test_newer_schema_is_a_clear_error(tmp_path: Path, read_only: bool) -> None:
    path = tmp_path / "future.db"
    EpisodeStore(path).close()
    conn = sqlite3.connect(path)
    conn.execute(f"PRAGMA user_version = {store_schema.CURRENT_VERSION + 1}")
    conn.close()
    before = digest(path)
    newer = store_schema.CURRENT_VERSION + 1
    with pytest.raises(StoreError, match=rf"future\.db.*version {newer} is newer") as info:
        EpisodeStore(path, read_only=read_only)
    assert str(path) in str(info.value)
    assert digest(path) == before


def test_not_a_database_is_a_one_line_error(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("these are my notes, not a database\n" * 20)
    for read_only in (False, True):
        with pytest.raises(StoreError) as info:
            EpisodeStore(path, read_only=read_only)
        message = str(info.value)
        assert str(path) in message and "\n" not in message
        assert isinstance(info.value.__cause__, sqlite3.DatabaseError)
    assert path.read_text() == "these are my notes, not a database\n" * 20
    assert sorted(os.listdir(tmp_path)) == ["notes.txt"]


def test_empty_file_is_a_new_store(tmp_path: Path) -> None:
    path = tmp_path / "empty.db"
    path.touch()
    with EpisodeStore(path) as store:
        assert store.count_episodes() == 0
        assert store.schema_version == store_schema.CURRENT_VERSION


def test_foreign_database_and_folder_are_refused(tmp_path: Path) -> None:
    other = tmp_path / "other.db"
    conn = sqlite3.connect(other)
    conn.execute("CREATE TABLE inventory (item TEXT)")
    conn.commit()
    conn.close()
    with pytest.raises(StoreError, match="not a pnpy episode store"):
        EpisodeStore(other)
    conn = sqlite3.connect(other)
    assert conn.execute("PRAGMA user_version").fetchone()[0] == 0  # not "migrated"
    conn.close()
    with pytest.raises(StoreError, match="directory"):
        EpisodeStore(tmp_path)


def test_read_only_does_not_write(tmp_path: Path) -> None:
    path = tmp_path / "m.db"
    writer = EpisodeStore(path)
    ids = fill(writer)
    writer.close()  # leaves episode c open, with a dead writer
    before = digest(path)

    with EpisodeStore(path, read_only=True) as reader:
        assert reader.read_only
        assert reader.episode(ids["c"]).outcome is None  # not marked aborted
        assert reader.aborted_on_open == ()
        assert len(list(reader.steps())) == 4
        with pytest.raises(StoreError, match="read-only"):
            reader.begin_episode("art", "static", 0.0)
        with pytest.raises(StoreError, match="read-only"):
            reader.record_step(ids["c"], 1, "a", "b", "c", 0.0, "static", 0.0)
        with pytest.raises(StoreError, match="read-only"):
            reader.set_setting("sigma", 1)
        with pytest.raises(StoreError, match="read-only"):
            reader.end_episode(ids["c"], "goal", 1.0)
        with pytest.raises(StoreError, match="read-only"):
            reader.mark_aborted()
        with pytest.raises(StoreError, match="read-only"):
            reader.record_action_engagement(ids["c"], "a", "p", 0.0, 1.0, None, 0, None)
    assert digest(path) == before
    wal = tmp_path / "m.db-wal"
    assert not wal.exists() or wal.stat().st_size == 0  # SQLite may create an empty one to read

    with pytest.raises(StoreError, match="no such episode store"):
        EpisodeStore(tmp_path / "missing.db", read_only=True)
    assert not (tmp_path / "missing.db").exists()

    old = tmp_path / "old.db"
    make_v1(old)
    old_digest = digest(old)
    with pytest.raises(StoreError, match="schema version 1.*without read_only"):
        EpisodeStore(old, read_only=True)
    assert digest(old) == old_digest


def test_aborted_marking_spares_live_and_finished_episodes(tmp_path: Path) -> None:
    path = tmp_path / "m.db"
    first = EpisodeStore(path)
    dead = first.begin_episode("art", "static", 1.0)
    first.record_action_engagement(dead, "a", "p", 1.0, 4.0, 0.5, 1, "MEDIUM")
    first.close()

    live_store = EpisodeStore(path)
    assert live_store.aborted_on_open == (dead,)
    assert live_store.episode(dead).ended_at == 4.0  # engagement was its last sign of life
    live = live_store.begin_episode("art", "ucbvi", 5.0)
    finished = live_store.begin_episode("art", "ucbvi", 5.0)
    live_store.end_episode(finished, "abandoned", 6.0)

    with EpisodeStore(path) as other:  # a second writer while the first is running
        assert other.aborted_on_open == ()
        assert other.episode(live).outcome is None
        assert other.episode(finished).outcome == "abandoned"
    live_store.record_step(live, 0, "s", "a", "n", 1.0, "ucbvi", 7.0)
    live_store.end_episode(live, "goal", 8.0)
    live_store.close()

    with EpisodeStore(path) as store:
        assert store.aborted_on_open == ()
        assert [e.outcome for e in store.episodes()] == ["aborted", "goal", "abandoned"]
        with pytest.raises(StoreError, match="already ended"):
            store.record_step(dead, 0, "s", "a", "n", 1.0, "static", 2.0)
        with pytest.raises(StoreError, match="already ended"):
            store.end_episode(dead, "goal", 2.0)


def test_invalid_records_are_refused_and_nothing_is_written(tmp_path: Path) -> None:
    with EpisodeStore(tmp_path / "m.db") as store:
        ep = store.begin_episode("art", "static", 0.0)
        store.record_step(ep, 0, "s", "a", "n", 1.0, "static", 1.0)
        with pytest.raises(StoreError, match="already has step h=0"):
            store.record_step(ep, 0, "s", "a", "n", 1.0, "static", 1.0)
        with pytest.raises(StoreError, match="no episode 99"):
            store.record_step(99, 0, "s", "a", "n", 1.0, "static", 1.0)
        with pytest.raises(ValueError, match="finite"):
            store.record_step(ep, 1, "s", "a", "n", math.nan, "static", 1.0)
        with pytest.raises(ValueError, match=">= 0"):
            store.record_step(ep, -1, "s", "a", "n", 1.0, "static", 1.0)
        with pytest.raises(TypeError):
            bad_state: Any = ("tuple", "state")
            store.record_step(ep, 1, bad_state, "a", "n", 1.0, "static", 1.0)
        with pytest.raises(ValueError, match="level"):
            store.record_action_engagement(ep, "a", "p", 0.0, 1.0, 0.5, 2, "VERY HIGH")
        with pytest.raises(ValueError, match="count is 0"):
            store.record_action_engagement(ep, "a", "p", 0.0, 1.0, 0.5, 0, None)
        with pytest.raises(ValueError, match="mean is required"):
            store.record_action_engagement(ep, "a", "p", 0.0, 1.0, None, 3, "LOW")
        with pytest.raises(ValueError, match="JSON"):
            store.set_setting("sigma", math.inf)
        with pytest.raises(ValueError, match="JSON"):
            store.begin_episode("art", "static", 0.0, meta={"when": object()})
        with pytest.raises(ValueError, match="empty"):
            store.end_episode(ep, "", 2.0)
        assert [s.h for s in store.steps()] == [0]
        assert list(store.action_engagement()) == []
        assert store.count_episodes() == 1
        store.end_episode(ep, "goal", 2.0)
        with pytest.raises(StoreError, match="already ended"):
            store.record_action_engagement(ep, "a", "p", 0.0, 1.0, None, 0, None)


def test_numpy_scalars_are_accepted(tmp_path: Path) -> None:
    np = pytest.importorskip("numpy", reason="needs numpy")
    with EpisodeStore(tmp_path / "m.db") as store:
        ep = store.begin_episode("art", "ucbvi", np.float64(1.5))
        store.record_step(
            np.int64(ep), np.int32(0), "s", "a", "n", np.float32(0.25), "ucbvi", np.float64(2.0)
        )
        store.record_action_engagement(ep, "a", "p", 1.0, 2.0, np.float64(0.5), np.int64(3), "MEDIUM")
        (step,) = store.steps(np.int64(ep))
        assert (type(step.h), step.h, step.reward) == (int, 0, 0.25)
        assert next(store.action_engagement(ep)).count == 3


def test_closed_store_refuses_use(tmp_path: Path) -> None:
    store = EpisodeStore(tmp_path / "m.db")
    store.close()
    store.close()  # idempotent
    with pytest.raises(StoreError, match="closed"):
        store.count_episodes()
    with pytest.raises(StoreError, match="closed"):
        store.begin_episode("art", "static", 0.0)
    assert "closed" in repr(store)


def test_reader_reads_while_a_writer_holds_a_write(tmp_path: Path) -> None:
    path = tmp_path / "m.db"
    with EpisodeStore(path) as writer, EpisodeStore(path, timeout=0.05) as hurried:
        ep = writer.begin_episode("art", "static", 0.0)
        writer.record_step(ep, 0, "s", "a", "n", 1.0, "static", 1.0)
        raw = sqlite3.connect(path, isolation_level=None)
        try:
            raw.execute("BEGIN IMMEDIATE")  # another writer, mid-transaction
            raw.execute(
                "INSERT INTO steps (episode_id, h, state, action, next_state, reward, policy, t)"
                " VALUES (?, 1, 's', 'a', 'n', 1.0, 'static', 2.0)",
                (ep,),
            )
            with EpisodeStore(path, read_only=True, timeout=0.05) as reader:
                assert [s.h for s in reader.steps(ep)] == [0]  # committed data only, no blocking
                assert reader.count_episodes() == 1
            # Writers that cannot get the lock in time get a StoreError, not a hang.
            with pytest.raises(StoreError, match="locked"):
                hurried.record_step(ep, 2, "s", "a", "n", 1.0, "static", 3.0)
            with pytest.raises(StoreError, match=r"m\.db.*locked"):
                EpisodeStore(path, timeout=0.05)
            raw.execute("COMMIT")
        finally:
            raw.close()
        assert [s.h for s in writer.steps(ep)] == [0, 1]
        hurried.record_step(ep, 2, "s", "a", "n", 1.0, "static", 3.0)
        assert [s.h for s in writer.steps(ep)] == [0, 1, 2]


def test_threads_share_one_store(tmp_path: Path) -> None:
    with EpisodeStore(tmp_path / "m.db") as store:
        episodes = [store.begin_episode("art", "static", float(i)) for i in range(4)]
        errors: list[BaseException] = []

        def run(ep: int) -> None:
            try:
                for h in range(15):
                    store.record_step(ep, h, f"{ep}/{h}", "a", "n", 0.5, "static", float(h))
                store.end_episode(ep, "goal", 99.0)
            except BaseException as exc:  # reported below
                errors.append(exc)

        threads = [threading.Thread(target=run, args=(ep,)) for ep in episodes]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        assert errors == []
        assert [(s.episode_id, s.h) for s in store.steps()] == [(ep, h) for ep in episodes for h in range(15)]
        assert store.count_episodes(completed_only=True) == 4


def test_backup_is_a_complete_store(tmp_path: Path) -> None:
    with EpisodeStore(tmp_path / "m.db") as store:
        fill(store)
        store.backup(tmp_path / "copy.db")
        originals = list(store.steps())
    with EpisodeStore(tmp_path / "copy.db", read_only=True) as copy:
        assert list(copy.steps()) == originals
        assert copy.check() == []


# ------------------------------------------------------------------ kill tests

CHILD = """
import sys
from pnpy.learning.store import EpisodeStore

path, mode = sys.argv[1], sys.argv[2]
store = EpisodeStore(path)
done = store.begin_episode("art", "static", 0.0)
store.record_step(done, 0, "s0", "describeTour", "s1", 1.0, "static", 0.5)
store.end_episode(done, "goal", 1.0)
ep = store.begin_episode("art", "ucbvi", 10.0, meta={"run": "kill-test"})
print(f"episode {ep}", flush=True)
h = 0
while True:
    if mode == "ack" and not sys.stdin.readline():
        break
    store.record_step(ep, h, f"s{h}", f"a{h % 3}", f"s{h + 1}", h / 10, "ucbvi", 10.0 + h)
    print(f"step {h}", flush=True)
    h += 1
"""


class ChildRun:
    """A child process recording steps, with line reads that cannot hang the test."""

    def __init__(self, tmp_path: Path, mode: str) -> None:
        script = tmp_path / "child.py"
        script.write_text(CHILD)
        self.stderr_path = tmp_path / "child.err"
        self.db = tmp_path / "killed.db"
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")]))
        with self.stderr_path.open("wb") as err:
            self.proc = subprocess.Popen(
                [sys.executable, str(script), str(self.db), mode],
                stdin=subprocess.PIPE if mode == "ack" else subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=err,
                env=env,
                bufsize=0,
            )
        self._buffer = b""

    def read_line(self, timeout: float = 30.0) -> str:
        """The child's next line; fails with its stderr if it dies or stalls."""
        while b"\n" not in self._buffer:
            assert self.proc.stdout is not None
            ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
            chunk = os.read(self.proc.stdout.fileno(), 4096) if ready else b""
            if not chunk:
                pytest.fail(f"child stalled or died; stderr:\n{self.stderr_path.read_text()}")
            self._buffer += chunk
        line, self._buffer = self._buffer.split(b"\n", 1)
        return line.decode()

    def rest(self) -> list[str]:
        """Complete lines still in the pipe once the child is dead."""
        assert self.proc.stdout is not None and self.proc.poll() is not None
        data = self._buffer + self.proc.stdout.read()
        return [line.decode() for line in data.split(b"\n")[:-1]]  # a cut-off last line is dropped

    def send(self, text: str) -> None:
        """Write to the child's stdin."""
        assert self.proc.stdin is not None
        self.proc.stdin.write(text.encode())
        self.proc.stdin.flush()

    def kill(self) -> None:
        """SIGKILL the child and reap it (so its pid is really gone)."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGKILL)
        self.proc.wait(timeout=30)

    def cleanup(self) -> None:
        """Never leave the child behind, whatever happened."""
        try:
            self.kill()
        finally:
            for pipe in (self.proc.stdin, self.proc.stdout):
                if pipe is not None:
                    pipe.close()


def check_killed_store(db: Path, episode: int, low: int, high: int) -> int:
    """Reopen after the kill: a prefix of the steps is there and the episode is aborted."""
    with EpisodeStore(db, read_only=True) as reader:  # a report right after the crash
        assert reader.episode(episode).outcome is None
        survived = len(list(reader.steps(episode)))
    with EpisodeStore(db) as store:
        assert store.aborted_on_open == (episode,)
        steps = list(store.steps(episode))
        assert low <= len(steps) <= high, (low, len(steps), high)
        assert len(steps) == survived
        assert steps == [
            Step(episode, h, f"s{h}", f"a{h % 3}", f"s{h + 1}", h / 10, "ucbvi", 10.0 + h)
            for h in range(len(steps))
        ]
        killed = store.episode(episode)
        assert killed.outcome == "aborted" and killed.meta == {"run": "kill-test"}
        assert killed.ended_at == (10.0 + len(steps) - 1 if steps else 10.0)
        first = store.episodes()[0]
        assert (first.outcome, len(list(store.steps(first.id)))) == ("goal", 1)
        assert store.check() == []
        return len(steps)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
def test_killed_writer_loses_at_most_the_step_in_flight(tmp_path: Path) -> None:
    n = 12
    child = ChildRun(tmp_path, "ack")
    try:
        episode = int(child.read_line().split()[1])
        for h in range(n):
            child.send("go\n")
            assert child.read_line() == f"step {h}"
        # The child is alive and waiting: another writer must not abort its episode.
        with EpisodeStore(child.db) as peer:
            assert peer.aborted_on_open == ()
            assert peer.episode(episode).outcome is None
            assert len(list(peer.steps(episode))) == n
        child.send("go\n")  # start step n, and kill it wherever it is
        child.kill()
    finally:
        child.cleanup()
    check_killed_store(child.db, episode, n, n + 1)


@pytest.mark.skipif(sys.platform == "win32", reason="SIGKILL is POSIX")
@pytest.mark.parametrize("n", [1, 40])
def test_killed_free_running_writer_keeps_every_reported_step(tmp_path: Path, n: int) -> None:
    child = ChildRun(tmp_path, "free")
    try:
        episode = int(child.read_line().split()[1])
        reported = [child.read_line() for _ in range(n)]
        child.kill()
        reported += [line for line in child.rest() if line.startswith("step ")]
    finally:
        child.cleanup()
    assert reported == [f"step {h}" for h in range(len(reported))]
    # Every step printed was committed; at most one more was committed unprinted.
    check_killed_store(child.db, episode, len(reported), len(reported) + 1)

