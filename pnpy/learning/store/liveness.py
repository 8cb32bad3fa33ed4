"""Whether the process that began an episode still runs, so the store can mark the episodes
of dead writers ``aborted``: a writer is identified by host, pid, the process's start time
(from Linux's ``/proc/<pid>/stat``, against PID reuse) and a token per open store."""

from __future__ import annotations

import json
import os
import socket
import uuid
from pathlib import Path
from typing import Any

__all__ = ["LIVE_TOKENS", "new_writer", "writer_alive"]

# Tokens of the stores open in this process: an episode written by this
# process is alive exactly while the store that began it is open.
LIVE_TOKENS: set[str] = set()


def _process_start(pid: int) -> int | None:
    """Start time of ``pid`` in clock ticks since boot (Linux), to detect PID reuse."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = stat[stat.rfind(")") + 2 :].split()
    try:
        return int(fields[19])  # field 22 of stat; fields[0] is field 3
    except (IndexError, ValueError):
        return None


def _process_alive(pid: int, start: int | None) -> bool:
    """Whether process ``pid`` (started at ``start`` if known) still runs on this host."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, owned by another user
    except OSError:
        return True  # cannot tell: never abort a possibly live run
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
        if stat[stat.rfind(")") + 2 :].split()[0] == "Z":
            return False  # zombie: dead, not yet reaped
    except (OSError, IndexError):
        pass
    return start is None or _process_start(pid) in (None, start)


def new_writer() -> dict[str, Any]:
    """Identity of this store object as a writer, stored with the episodes it begins."""
    pid = os.getpid()
    return {
        "host": socket.gethostname(),
        "pid": pid,
        "start": _process_start(pid),
        "token": uuid.uuid4().hex,
    }


def writer_alive(writer: str | None) -> bool:
    """Whether the writer recorded in an episode may still be running."""
    if not writer:
        return False
    try:
        info = json.loads(writer)
        host, pid, start, token = info["host"], int(info["pid"]), info["start"], info["token"]
    except (ValueError, TypeError, KeyError):
        return False
    if host != socket.gethostname():
        return False  # WAL needs one host: the file was moved here, its writer is gone
    if pid == os.getpid():
        return token in LIVE_TOKENS
    return _process_alive(pid, start)
