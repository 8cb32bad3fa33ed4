"""The annotations CSV of ``pnpy engagement train``: ``video,time_s,engagement`` per line.

``video`` is a file name inside the video folder, ``time_s`` seconds from the video's start and
``engagement`` the annotated value in [0, 1]. Pure Python; every problem is one
``EngagementError`` naming the file and line.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

from pnpy.engagement.errors import EngagementError

COLUMNS = ("video", "time_s", "engagement")


def read_annotations(path: str | Path) -> dict[str, list[tuple[float, float]]]:
    """Video name -> ``(time_s, engagement)`` pairs sorted by time."""
    file = Path(path)
    if not file.is_file():
        raise EngagementError(file, "no such annotations file")
    by_video: dict[str, list[tuple[float, float]]] = {}
    try:
        with file.open(newline="", encoding="utf-8-sig") as handle:
            reader = csv.DictReader(handle)
            header = [h.strip() for h in (reader.fieldnames or [])]
            if not set(COLUMNS) <= set(header):
                raise EngagementError(file, f"needs the header {','.join(COLUMNS)}")
            reader.fieldnames = header
            for row in reader:
                line = reader.line_num
                if not any((v or "").strip() for v in row.values()):
                    continue
                video = (row.get("video") or "").strip()
                if not video:
                    raise EngagementError(file, f"line {line}: empty video name")
                t = _number(file, line, "time_s", row.get("time_s"))
                value = _number(file, line, "engagement", row.get("engagement"))
                if t < 0:
                    raise EngagementError(file, f"line {line}: negative time_s {t}")
                if not 0.0 <= value <= 1.0:
                    raise EngagementError(file, f"line {line}: engagement {value} outside [0, 1]")
                by_video.setdefault(video, []).append((t, value))
    except UnicodeDecodeError:
        raise EngagementError(file, "not a UTF-8 text CSV file") from None
    except csv.Error as exc:
        raise EngagementError(file, f"bad CSV: {exc}") from None
    if not by_video:
        raise EngagementError(file, "holds no annotations")
    return {video: sorted(rows) for video, rows in by_video.items()}


def _number(file: Path, line: int, column: str, text: str | None) -> float:
    try:
        value = float((text or "").strip())
    except ValueError:
        raise EngagementError(file, f"line {line}: {column} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise EngagementError(file, f"line {line}: {column} is not finite")
    return value
