"""Schema and versioned migrations of the SQLite episode store.

Every layout the store file has ever had is reached by applying the
migrations below in order, starting from an empty file (version 0). A new
store therefore runs exactly the same code path as an old file being
upgraded, so the migration path is exercised on every fresh store.

Rules for adding a version: append one ``Migration`` to ``MIGRATIONS``; never
edit or reorder a published one (files in the field were built by it). The
version of a file is kept in ``PRAGMA user_version``.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from dataclasses import dataclass

from pnpy.core.levels import LEVELS  # the levels ``action_engagement.level`` may hold (or NULL)

#: ``PRAGMA application_id`` of a pnpy episode store ("pnpy" in ASCII), so an
#: unrelated SQLite database is recognised and refused instead of "migrated".
APPLICATION_ID: int = 0x706E7079



@dataclass(frozen=True)
class Migration:
    """One step of the schema history: brings a file from ``version - 1`` to ``version``."""

    version: int
    summary: str
    apply: Callable[[sqlite3.Connection], None]


def _run(conn: sqlite3.Connection, statements: tuple[str, ...]) -> None:
    """Execute statements one by one (``executescript`` would commit mid-migration)."""
    for sql in statements:
        conn.execute(sql)


def _v1_initial(conn: sqlite3.Connection) -> None:
    """Version 1: episodes, their steps and the learner's settings."""
    _run(
        conn,
        (
            f"PRAGMA application_id = {APPLICATION_ID}",
            """CREATE TABLE episodes (
                id         INTEGER PRIMARY KEY AUTOINCREMENT,
                plan       TEXT NOT NULL,
                policy     TEXT NOT NULL,
                started_at REAL NOT NULL,
                ended_at   REAL,
                outcome    TEXT
            )""",
            """CREATE TABLE steps (
                episode_id INTEGER NOT NULL REFERENCES episodes(id),
                h          INTEGER NOT NULL CHECK (h >= 0),
                state      TEXT NOT NULL,
                action     TEXT NOT NULL,
                next_state TEXT NOT NULL,
                reward     REAL NOT NULL,
                t          REAL NOT NULL,
                PRIMARY KEY (episode_id, h)
            )""",
            """CREATE TABLE settings (
                key   TEXT PRIMARY KEY,
                value TEXT NOT NULL
            )""",
        ),
    )


def _v2_policy_meta_engagement(conn: sqlite3.Connection) -> None:
    """Version 2: per-step policy, episode meta and writer, per-action engagement."""
    _run(
        conn,
        (
            "ALTER TABLE episodes ADD COLUMN meta TEXT NOT NULL DEFAULT '{}'",
            # Who wrote the episode (host, pid, process start, store token) so
            # that only episodes of dead writers are marked aborted.
            "ALTER TABLE episodes ADD COLUMN writer TEXT",
            "ALTER TABLE steps ADD COLUMN policy TEXT NOT NULL DEFAULT ''",
            # Before version 2 the episode's policy chose every step.
            """UPDATE steps SET policy =
                   (SELECT e.policy FROM episodes AS e WHERE e.id = steps.episode_id)""",
            f"""CREATE TABLE action_engagement (
                episode_id INTEGER NOT NULL REFERENCES episodes(id),
                seq        INTEGER NOT NULL CHECK (seq >= 0),
                action     TEXT NOT NULL,
                place      TEXT NOT NULL,
                started_at REAL NOT NULL,
                ended_at   REAL NOT NULL,
                mean       REAL,
                count      INTEGER NOT NULL CHECK (count >= 0),
                level      TEXT CHECK (level IS NULL OR level IN {LEVELS!r}),
                PRIMARY KEY (episode_id, seq)
            )""",
            "CREATE INDEX episodes_plan_policy ON episodes (plan, policy)",
            "CREATE INDEX episodes_open ON episodes (id) WHERE outcome IS NULL",
        ),
    )


MIGRATIONS: tuple[Migration, ...] = (
    Migration(1, "episodes, steps, settings", _v1_initial),
    Migration(2, "steps.policy, episodes.meta/writer, action_engagement", _v2_policy_meta_engagement),
)

#: The schema version this code writes and reads.
CURRENT_VERSION: int = MIGRATIONS[-1].version

#: Columns of each table, in the order ``export_csv`` writes them.
TABLE_COLUMNS: dict[str, tuple[str, ...]] = {
    "episodes": ("id", "plan", "policy", "started_at", "ended_at", "outcome", "meta", "writer"),
    "steps": ("episode_id", "h", "state", "action", "next_state", "reward", "policy", "t"),
    "action_engagement": (
        "episode_id",
        "seq",
        "action",
        "place",
        "started_at",
        "ended_at",
        "mean",
        "count",
        "level",
    ),
    "settings": ("key", "value"),
}

#: Ordering of each table's rows on export (its primary key).
TABLE_ORDER: dict[str, str] = {
    "episodes": "id",
    "steps": "episode_id, h",
    "action_engagement": "episode_id, seq",
    "settings": "key",
}


def pending(from_version: int) -> tuple[Migration, ...]:
    """Migrations still to apply to a file at ``from_version``, in order."""
    return tuple(m for m in MIGRATIONS if m.version > from_version)


def migrate(conn: sqlite3.Connection, from_version: int) -> int:
    """Apply the pending migrations on ``conn`` (inside the caller's transaction).

    Returns the new version. The caller owns ``BEGIN``/``COMMIT`` so that the
    whole upgrade is atomic: a crash midway leaves the file at its old version.
    """
    version = from_version
    for migration in pending(from_version):
        migration.apply(conn)
        version = migration.version
    conn.execute(f"PRAGMA user_version = {int(version)}")
    return version
