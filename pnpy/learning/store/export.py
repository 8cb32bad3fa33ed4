"""Copies of an episode store: one CSV file per table, and a consistent SQLite backup. Both
read through the store's open connection, so they work while a writer appends."""

from __future__ import annotations

import csv
import os
import sqlite3
import threading
from collections.abc import Callable
from pathlib import Path

from pnpy.learning.store.records import StoreError
from pnpy.learning.store.schema import TABLE_COLUMNS, TABLE_ORDER

__all__ = ["backup_file", "export_tables"]

Connection = Callable[[], sqlite3.Connection]
"""The store's open connection (StoreError once it is closed)."""


def export_tables(
    path: Path, live: Connection, lock: threading.RLock, out_dir: str | os.PathLike[str], batch: int
) -> list[Path]:
    """Write one CSV per table (header row; NULL as empty) and return their paths.

    All tables come from one read snapshot, so they agree even while a
    writer appends. Each file is written aside and renamed into place.
    ``path`` names the store in errors; rows are fetched ``batch`` at a time.
    """
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise StoreError(f"{out}: cannot create export folder: {exc}") from exc
    written: list[Path] = []
    with lock:
        conn = live()
        try:
            conn.execute("BEGIN")  # deferred: a read snapshot, takes no write lock
            for table, columns in TABLE_COLUMNS.items():
                written.append(_export_table(conn, out, table, columns, batch))
        except sqlite3.Error as exc:
            raise StoreError(f"{path}: export failed: {exc}") from exc
        finally:
            if conn.in_transaction:
                conn.execute("COMMIT")
    return written


def _export_table(conn: sqlite3.Connection, out: Path, table: str, columns: tuple[str, ...], batch: int) -> Path:
    """Stream one table into ``out/<table>.csv``."""
    target = out / f"{table}.csv"
    partial = out / f".{table}.csv.partial"
    order = TABLE_ORDER[table]
    cursor = conn.execute(f"SELECT {', '.join(columns)} FROM {table} ORDER BY {order}")
    try:
        with partial.open("w", newline="", encoding="utf-8") as fh:
            writer = csv.writer(fh)
            writer.writerow(columns)
            while rows := cursor.fetchmany(batch):
                writer.writerows(rows)
        partial.replace(target)
    except OSError as exc:
        partial.unlink(missing_ok=True)
        raise StoreError(f"{target}: cannot write export: {exc}") from exc
    return target


def backup_file(path: Path, live: Connection, lock: threading.RLock, dest: str | os.PathLike[str]) -> Path:
    """Copy the store to ``dest`` consistently, even while it is being written.

    Copying the .db file by hand can miss commits still in its -wal file.
    """
    target = Path(dest)
    with lock:
        conn = live()
        try:
            copy = sqlite3.connect(target)
            try:
                conn.backup(copy)
            finally:
                copy.close()
        except sqlite3.Error as exc:
            raise StoreError(f"{path}: backup to {target} failed: {exc}") from exc
    return target
