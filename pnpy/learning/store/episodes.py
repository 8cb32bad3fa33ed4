"""The episode store itself: `EpisodeStore`, its SQL, and its transactions.

Guarantees (see docs/store.md and `pnpy.learning.store`): every write is one committed,
fsynced transaction; episodes of dead writers are marked ``aborted`` when a writer opens the
file (`liveness`); the schema is migrated forward on open (`schema`); values are checked
before any SQL (`validation`); CSV export and backup are in `export`.
"""

from __future__ import annotations

import json
import os
import sqlite3
import threading
import weakref
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

from pnpy.core.levels import LEVELS
from pnpy.learning.store.export import backup_file, export_tables
from pnpy.learning.store.liveness import LIVE_TOKENS, new_writer, writer_alive
from pnpy.learning.store.records import ABORTED, ActionEngagement, Episode, Step, StoreError, Transition
from pnpy.learning.store.schema import APPLICATION_ID, CURRENT_VERSION, migrate
from pnpy.learning.store.validation import count_arg, json_arg, name_arg, number_arg, text_arg

__all__ = ["EpisodeStore"]

_BATCH = 1000  # rows fetched per query by the iterators (bounded memory, no long reads)


def _by_episode(alias: str, episode_id: int | None) -> tuple[str, tuple[Any, ...]]:
    """WHERE clause and parameters selecting one episode's rows, or all rows."""
    if episode_id is None:
        return "1", ()
    return f"{alias}.episode_id = ?", (count_arg("episode_id", episode_id),)


# ----------------------------------------------------------------------- store


class EpisodeStore:
    """A durable store of episodes in one SQLite file (WAL mode).

    ``EpisodeStore(path)`` opens or creates the file as a writer: it migrates
    the schema and marks episodes of dead writers ``aborted``. With
    ``read_only=True`` nothing is changed and writes raise ``StoreError``.
    Safe to share between threads of one process.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        read_only: bool = False,
        timeout: float = 10.0,
        power_safe: bool = True,
    ) -> None:
        """`power_safe=False` keeps every commit safe from a killed process but not from a
        power cut (SQLite's synchronous=NORMAL in WAL mode): much faster for simulations."""
        self._power_safe = power_safe
        self._path = Path(path)
        self._read_only = read_only
        self._lock = threading.RLock()
        self._writer = new_writer()
        self._writer_json = json.dumps(self._writer, sort_keys=True)
        self._conn: sqlite3.Connection | None = None
        self.aborted_on_open: tuple[int, ...] = ()
        """Ids of the episodes this open marked ``aborted``."""
        try:
            self._conn = self._connect(timeout)
            if read_only:
                self._check_readable()
            else:
                self._prepare_writer()
                LIVE_TOKENS.add(self._writer["token"])
                weakref.finalize(self, LIVE_TOKENS.discard, self._writer["token"])
                self.aborted_on_open = self.mark_aborted()
        except StoreError:
            self._close_quietly()
            raise
        except sqlite3.Error as exc:
            self._close_quietly()
            raise StoreError(f"{self._path}: cannot open episode store: {exc}") from exc

    # -- opening

    def _connect(self, timeout: float) -> sqlite3.Connection:
        """Open the connection in autocommit mode (transactions are explicit)."""
        if self._path.is_dir():
            raise StoreError(f"{self._path}: is a directory, not an episode store")
        if self._read_only:
            if not self._path.is_file():
                raise StoreError(f"{self._path}: no such episode store")
            target, uri = self._path.resolve().as_uri() + "?mode=ro", True
        else:
            try:
                self._path.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise StoreError(f"{self._path}: cannot create its folder: {exc}") from exc
            target, uri = str(self._path), False
        conn = sqlite3.connect(
            target, uri=uri, timeout=timeout, isolation_level=None, check_same_thread=False
        )
        conn.execute(f"PRAGMA busy_timeout = {int(timeout * 1000)}")
        return conn

    def _header(self) -> tuple[int, int, int]:
        """(application_id, user_version, number of schema objects) of the file."""
        conn = self._live()
        app_id = conn.execute("PRAGMA application_id").fetchone()[0]
        version = conn.execute("PRAGMA user_version").fetchone()[0]
        objects = conn.execute("SELECT count(*) FROM sqlite_master").fetchone()[0]
        return app_id, version, objects

    def _check_header(self, app_id: int, version: int, objects: int) -> None:
        """Refuse foreign databases and files from a newer pnpy."""
        blank = app_id == 0 and version == 0 and objects == 0  # a new or empty file
        if app_id != APPLICATION_ID and not blank:
            raise StoreError(f"{self._path}: an SQLite database, but not a pnpy episode store")
        if version > CURRENT_VERSION:
            raise StoreError(
                f"{self._path}: schema version {version} is newer than this pnpy knows "
                f"({CURRENT_VERSION}); upgrade pnpy to open it"
            )

    def _check_readable(self) -> None:
        """A read-only store must already be at the current schema (it cannot migrate)."""
        app_id, version, objects = self._header()
        self._check_header(app_id, version, objects)
        if version < CURRENT_VERSION:
            what = "is empty" if version == 0 else f"has schema version {version}"
            raise StoreError(
                f"{self._path}: {what}, this pnpy needs {CURRENT_VERSION}; "
                "open it once without read_only to create or migrate it"
            )
        self._live().execute("PRAGMA query_only = ON")

    def _prepare_writer(self) -> None:
        """Check the header, switch to WAL with full fsync, then migrate atomically."""
        conn = self._live()
        self._check_header(*self._header())
        conn.execute("PRAGMA journal_mode = WAL")
        # FULL: a commit survives power loss, not just a kill; NORMAL: a kill only.
        conn.execute(f"PRAGMA synchronous = {'FULL' if self._power_safe else 'NORMAL'}")
        conn.execute("PRAGMA foreign_keys = ON")
        with self._transaction():
            # Re-read inside the write lock: another writer may have migrated meanwhile.
            app_id, version, objects = self._header()
            self._check_header(app_id, version, objects)
            if version < CURRENT_VERSION:
                migrate(conn, version)

    # -- plumbing

    def _live(self) -> sqlite3.Connection:
        """The open connection, or StoreError once closed."""
        if self._conn is None:
            raise StoreError(f"{self._path}: episode store is closed")
        return self._conn

    def _writable(self) -> sqlite3.Connection:
        """The connection, refusing writes on a read-only store."""
        if self._read_only:
            raise StoreError(f"{self._path}: episode store is open read-only")
        return self._live()

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        """One write transaction (BEGIN IMMEDIATE ... COMMIT), rolled back on error."""
        with self._lock:
            conn = self._writable()
            try:
                conn.execute("BEGIN IMMEDIATE")
            except sqlite3.Error as exc:
                raise StoreError(f"{self._path}: cannot start a write: {exc}") from exc
            try:
                yield conn
                conn.execute("COMMIT")
            except BaseException as exc:
                if conn.in_transaction:
                    try:
                        conn.execute("ROLLBACK")
                    except sqlite3.Error:
                        pass  # SQLite already rolled back (e.g. after an I/O error)
                if isinstance(exc, sqlite3.Error):
                    raise StoreError(f"{self._path}: write failed: {exc}") from exc
                raise

    def _query(self, sql: str, params: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
        """Run one read query and fetch all of its rows."""
        with self._lock:
            conn = self._live()
            try:
                return conn.execute(sql, params).fetchall()
            except sqlite3.Error as exc:
                raise StoreError(f"{self._path}: read failed: {exc}") from exc

    def _close_quietly(self) -> None:
        """Close the connection after a failed open, ignoring errors."""
        LIVE_TOKENS.discard(self._writer["token"])
        if self._conn is not None:
            try:
                self._conn.close()
            except sqlite3.Error:
                pass
            self._conn = None

    def _require_open(self, conn: sqlite3.Connection, episode_id: int) -> None:
        """StoreError unless the episode exists and has not ended."""
        row = conn.execute("SELECT outcome FROM episodes WHERE id = ?", (episode_id,)).fetchone()
        if row is None:
            raise StoreError(f"{self._path}: no episode {episode_id}")
        if row[0] is not None:
            raise StoreError(f"{self._path}: episode {episode_id} has already ended ({row[0]})")

    # -- lifecycle

    @property
    def path(self) -> Path:
        """The store file."""
        return self._path

    @property
    def read_only(self) -> bool:
        """Whether this store was opened with ``read_only=True``."""
        return self._read_only

    @property
    def schema_version(self) -> int:
        """The schema version of the open file."""
        return int(self._query("PRAGMA user_version")[0][0])

    def close(self) -> None:
        """Close the file; idempotent. Episodes left open are aborted by the next writer."""
        with self._lock:
            if self._conn is None:
                return
            LIVE_TOKENS.discard(self._writer["token"])
            conn, self._conn = self._conn, None
            try:
                conn.close()
            except sqlite3.Error as exc:
                raise StoreError(f"{self._path}: close failed: {exc}") from exc

    def __enter__(self) -> EpisodeStore:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    def __repr__(self) -> str:
        mode = "read-only" if self._read_only else "writer"
        state = "closed" if self._conn is None else "open"
        return f"EpisodeStore({str(self._path)!r}, {mode}, {state})"

    # -- writing

    def begin_episode(
        self, plan: str, policy: str, started_at: float, meta: Mapping[str, Any] | None = None
    ) -> int:
        """Start an episode and return its id (committed at once)."""
        plan, policy = name_arg("plan", plan), name_arg("policy", policy)
        started = number_arg("started_at", started_at)
        if meta is not None and not isinstance(meta, Mapping):
            raise TypeError(f"meta must be a mapping, not {type(meta).__name__}")
        meta_json = json_arg("meta", dict(meta or {}))
        with self._transaction() as conn:
            cur = conn.execute(
                "INSERT INTO episodes (plan, policy, started_at, meta, writer) VALUES (?, ?, ?, ?, ?)",
                (plan, policy, started, meta_json, self._writer_json),
            )
            return int(cur.lastrowid)  # type: ignore[arg-type]

    def record_step(
        self,
        episode_id: int,
        h: int,
        state: str,
        action: str,
        next_state: str,
        reward: float,
        policy: str,
        t: float,
    ) -> None:
        """Record the transition taken at step ``h`` (committed and fsynced at once)."""
        episode_id, h = count_arg("episode_id", episode_id), count_arg("h", h)
        row = (
            episode_id,
            h,
            text_arg("state", state),
            text_arg("action", action),
            text_arg("next_state", next_state),
            number_arg("reward", reward),
            name_arg("policy", policy),
            number_arg("t", t),
        )
        with self._transaction() as conn:
            self._require_open(conn, episode_id)
            if conn.execute(
                "SELECT 1 FROM steps WHERE episode_id = ? AND h = ?", (episode_id, h)
            ).fetchone():
                raise StoreError(f"{self._path}: episode {episode_id} already has step h={h}")
            conn.execute(
                "INSERT INTO steps (episode_id, h, state, action, next_state, reward, policy, t)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?)",
                row,
            )

    def record_action_engagement(
        self,
        episode_id: int,
        action: str,
        place: str,
        started_at: float,
        ended_at: float,
        mean: float | None,
        count: int,
        level: str | None,
    ) -> int:
        """Record the engagement measured during one action; returns its ``seq`` in the episode."""
        episode_id = count_arg("episode_id", episode_id)
        action, place = text_arg("action", action), text_arg("place", place)
        started, ended = number_arg("started_at", started_at), number_arg("ended_at", ended_at)
        count = count_arg("count", count)
        if count == 0:
            if mean is not None or level is not None:
                raise ValueError("mean and level must be None when count is 0 (no samples)")
            mean_value: float | None = None
        else:
            if mean is None:
                raise ValueError(f"mean is required when count is {count}")
            mean_value = number_arg("mean", mean)
        if level is not None and level not in LEVELS:
            raise ValueError(f"level must be one of {LEVELS} or None, got {level!r}")
        with self._transaction() as conn:
            self._require_open(conn, episode_id)
            seq = conn.execute(
                "SELECT coalesce(max(seq) + 1, 0) FROM action_engagement WHERE episode_id = ?",
                (episode_id,),
            ).fetchone()[0]
            conn.execute(
                "INSERT INTO action_engagement"
                " (episode_id, seq, action, place, started_at, ended_at, mean, count, level)"
                " VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?)",
                (episode_id, seq, action, place, started, ended, mean_value, count, level),
            )
            return int(seq)

    def end_episode(self, episode_id: int, outcome: str, ended_at: float) -> None:
        """Close an episode with its outcome (e.g. 'goal', 'stopped'); it must still be open."""
        episode_id = count_arg("episode_id", episode_id)
        outcome = name_arg("outcome", outcome)
        ended = number_arg("ended_at", ended_at)
        with self._transaction() as conn:
            self._require_open(conn, episode_id)
            conn.execute(
                "UPDATE episodes SET outcome = ?, ended_at = ? WHERE id = ?",
                (outcome, ended, episode_id),
            )

    def mark_aborted(self) -> tuple[int, ...]:
        """Mark ``aborted`` every open episode whose writer is gone; returns their ids.

        ``ended_at`` becomes the last time recorded in the episode (its latest
        step or engagement record, else its start): when it was last known alive.
        Runs on every writer open; callable again, e.g. by a long-lived service.
        """
        with self._transaction() as conn:
            stale = [
                int(episode_id)
                for episode_id, writer in conn.execute(
                    "SELECT id, writer FROM episodes WHERE outcome IS NULL ORDER BY id"
                ).fetchall()
                if not writer_alive(writer)
            ]
            for episode_id in stale:
                conn.execute(
                    """UPDATE episodes SET outcome = ?, ended_at = max(
                           started_at,
                           coalesce((SELECT max(t) FROM steps WHERE episode_id = ?), started_at),
                           coalesce((SELECT max(ended_at) FROM action_engagement
                                     WHERE episode_id = ?), started_at))
                       WHERE id = ?""",
                    (ABORTED, episode_id, episode_id, episode_id),
                )
            return tuple(stale)

    # -- settings

    def set_setting(self, key: str, value: Any) -> None:
        """Store a JSON value under ``key`` (e.g. the model's sigma or H), replacing any."""
        key = name_arg("key", key)
        encoded = json_arg(f"setting {key!r}", value)
        with self._transaction() as conn:
            conn.execute(
                "INSERT OR REPLACE INTO settings (key, value) VALUES (?, ?)",
                (key, encoded),
            )

    def get_setting(self, key: str, default: Any = None) -> Any:
        """The value stored under ``key``, or ``default`` when there is none."""
        rows = self._query("SELECT value FROM settings WHERE key = ?", (text_arg("key", key),))
        return json.loads(rows[0][0]) if rows else default

    def settings(self) -> dict[str, Any]:
        """All settings as a dict."""
        return {k: json.loads(v) for k, v in self._query("SELECT key, value FROM settings ORDER BY key")}

    # -- reading

    @staticmethod
    def _episode_filter(
        plan: str | None, policy: str | None, completed_only: bool
    ) -> tuple[str, tuple[Any, ...]]:
        """WHERE clause (on alias ``e``) and parameters for the episode filters."""
        clauses, params = ["1"], []
        if plan is not None:
            clauses.append("e.plan = ?")
            params.append(plan)
        if policy is not None:
            clauses.append("e.policy = ?")
            params.append(policy)
        if completed_only:
            clauses.append("e.outcome IS NOT NULL AND e.outcome != ?")
            params.append(ABORTED)
        return " AND ".join(clauses), tuple(params)

    def episodes(
        self, plan: str | None = None, policy: str | None = None, completed_only: bool = False
    ) -> list[Episode]:
        """Episodes in id order; ``completed_only`` keeps those ended by ``end_episode``."""
        where, params = self._episode_filter(plan, policy, completed_only)
        rows = self._query(
            "SELECT e.id, e.plan, e.policy, e.started_at, e.ended_at, e.outcome, e.meta"
            f" FROM episodes AS e WHERE {where} ORDER BY e.id",
            params,
        )
        return [_episode(row) for row in rows]

    def episode(self, episode_id: int) -> Episode:
        """One episode by id (StoreError if there is none)."""
        rows = self._query(
            "SELECT id, plan, policy, started_at, ended_at, outcome, meta FROM episodes WHERE id = ?",
            (count_arg("episode_id", episode_id),),
        )
        if not rows:
            raise StoreError(f"{self._path}: no episode {episode_id}")
        return _episode(rows[0])

    def count_episodes(
        self, plan: str | None = None, policy: str | None = None, completed_only: bool = False
    ) -> int:
        """Number of episodes matching the same filters as ``episodes``."""
        where, params = self._episode_filter(plan, policy, completed_only)
        return int(self._query(f"SELECT count(*) FROM episodes AS e WHERE {where}", params)[0][0])

    def _paged(
        self, columns: str, table: str, where: str, params: tuple[Any, ...], key: tuple[str, str]
    ) -> Iterator[tuple[Any, ...]]:
        """Rows of ``table`` in ``key`` order, fetched in batches.

        Each batch is one short query, so iterating never holds a read
        transaction open (which would stop WAL checkpoints) nor all rows in memory.
        """
        first, second = key
        last: tuple[Any, Any] | None = None
        extra: tuple[Any, ...]
        while True:
            after, extra = "", ()
            if last is not None:
                after = f" AND ({first} > ? OR ({first} = ? AND {second} > ?))"
                extra = (last[0], last[0], last[1])
            rows = self._query(
                f"SELECT {columns}, {first}, {second} FROM {table} WHERE {where}{after}"
                f" ORDER BY {first}, {second} LIMIT {_BATCH}",
                params + extra,
            )
            for row in rows:
                yield row[:-2]
            if len(rows) < _BATCH:
                return
            last = rows[-1][-2:]

    def steps(self, episode_id: int | None = None) -> Iterator[Step]:
        """Steps of one episode, or of all, in (episode, h) order."""
        where, params = _by_episode("s", episode_id)
        columns = "s.episode_id, s.h, s.state, s.action, s.next_state, s.reward, s.policy, s.t"
        for row in self._paged(columns, "steps AS s", where, params, ("s.episode_id", "s.h")):
            yield Step(*row)

    def transitions(
        self, plan: str | None = None, policy: str | None = None, completed_only: bool = False
    ) -> Iterator[Transition]:
        """(h, state, action, reward, next_state) of every step, for rebuilding a learner.

        Aborted episodes are included by default: their steps were observed
        all the same. ``plan``/``policy``/``completed_only`` filter by episode.
        """
        where, params = self._episode_filter(plan, policy, completed_only)
        for row in self._paged(
            "s.h, s.state, s.action, s.reward, s.next_state",
            "steps AS s JOIN episodes AS e ON e.id = s.episode_id",
            where,
            params,
            ("s.episode_id", "s.h"),
        ):
            yield Transition(*row)

    def action_engagement(self, episode_id: int | None = None) -> Iterator[ActionEngagement]:
        """Engagement records of one episode, or of all, in (episode, seq) order."""
        where, params = _by_episode("a", episode_id)
        columns = (
            "a.episode_id, a.seq, a.action, a.place, a.started_at, a.ended_at, a.mean, a.count, a.level"
        )
        key = ("a.episode_id", "a.seq")
        for row in self._paged(columns, "action_engagement AS a", where, params, key):
            yield ActionEngagement(*row)

    # -- export and maintenance

    def check(self) -> list[str]:
        """SQLite's quick integrity check: an empty list when the file is sound."""
        problems = [row[0] for row in self._query("PRAGMA quick_check")]
        return [] if problems == ["ok"] else problems

    def export_csv(self, out_dir: str | os.PathLike[str]) -> list[Path]:
        """Write one CSV per table (header row; NULL as empty) and return their paths.

        All tables come from one read snapshot, so they agree even while a
        writer appends. Each file is written aside and renamed into place.
        """
        return export_tables(self._path, self._live, self._lock, out_dir, _BATCH)

    def backup(self, dest: str | os.PathLike[str]) -> Path:
        """Copy the store to ``dest`` consistently, even while it is being written.

        Copying the .db file by hand can miss commits still in its -wal file.
        """
        return backup_file(self._path, self._live, self._lock, dest)


def _episode(row: tuple[Any, ...]) -> Episode:
    """An `Episode` from a row of (id, plan, policy, started_at, ended_at, outcome, meta JSON)."""
    eid, plan, policy, started_at, ended_at, outcome, meta = row
    return Episode(eid, plan, policy, started_at, ended_at, outcome, meta=json.loads(meta))
