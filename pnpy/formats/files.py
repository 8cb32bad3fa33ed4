"""Plan files on disk: which extensions are plans, reading one safely, naming a template's
instance (`FILE.yaml#NAME`), and finding the sub-plan file an action names.

The loader (`pnpy.formats.loader`) and the YAML compiler (a `subplan:` step) both read these;
this module imports neither.
"""

from __future__ import annotations

import os
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError, display_path

MAX_PLAN_BYTES = 16 * 1024 * 1024
"""Plans are hand-written or generated nets: anything bigger is refused, not parsed."""

PLAN_EXTENSIONS = (".pnml", ".yaml", ".yml", ".plan")


def read_plan_bytes(path: Path, max_bytes: int = MAX_PLAN_BYTES) -> bytes:
    """A plan file's bytes, or a PlanError for missing, oversized, empty or binary files."""
    shown = display_path(path)
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise PlanError("no such plan file", Location(shown)) from None
    except OSError as exc:
        raise PlanError(f"cannot read plan file: {exc.strerror}", Location(shown)) from None
    if path.is_dir():
        raise PlanError("is a directory, not a plan file", Location(shown))
    if size > max_bytes:
        raise PlanError(
            f"file is {size / 1e6:.1f} MB, over the {max_bytes / 1e6:.0f} MB limit for plan files",
            Location(shown),
        )
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise PlanError(f"cannot read plan file: {exc.strerror}", Location(shown)) from None
    if not data.strip():
        raise PlanError("empty plan file", Location(shown, 1, 1))
    if b"\x00" in data[:8192]:
        raise PlanError("binary data, not a plan file", Location(shown, 1, 1))
    return data


def split_instance(path: str | Path) -> tuple[Path, str | None]:
    """`tours.yaml#death` -> (tours.yaml, "death"): one instance of a YAML template file."""
    text = str(path)
    head, sep, name = text.rpartition("#")
    if sep and head.lower().endswith((".yaml", ".yml")) and name:
        return Path(head), name
    return Path(text), None


def find_subplan_file(directory: Path, name: str, listing: frozenset[str] | None = None) -> Path | None:
    """The plan file called `name` in `directory`, if any (PNML first, as upstream).

    `listing` (the directory's file names, see `plan_file_names`) saves a lookup per name; a
    name no file system could hold (too long, a NUL) names no file.
    """
    names = plan_file_names(directory) if listing is None else listing
    for ext in PLAN_EXTENSIONS:
        if f"{name}{ext}" in names:
            return directory / f"{name}{ext}"
    return None


def plan_file_names(directory: Path) -> frozenset[str]:
    """Names of the plan files in `directory` (empty when it cannot be listed)."""
    try:
        entries = list(os.scandir(directory))
    except OSError:
        return frozenset()
    out = set()
    for entry in entries:
        try:
            if entry.name.lower().endswith(PLAN_EXTENSIONS) and entry.is_file():
                out.add(entry.name)
        except OSError:
            continue
    return frozenset(out)


def is_file(path: Path) -> bool:
    """`path.is_file()`, false for a path no file system could hold (too long, a NUL...)."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False
