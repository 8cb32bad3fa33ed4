"""Rule files: reading one by its extension, and finding the ones that sit beside a plan.

`X.er` (PNPgen) and `X.rules.yaml` / `X.rules.yml` (pnpy) beside `X.plan` apply to it, as
upstream's generator is given `X.er` with `X.plan`.
"""

from __future__ import annotations

from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError, display_path
from pnpy.exec_rules.er_format import parse_er
from pnpy.exec_rules.model import Rule
from pnpy.exec_rules.yamlrules import parse_rules_yaml

MAX_RULES_BYTES = 4 * 1024 * 1024
"""Rule files are hand-written: anything bigger is refused, not parsed."""

SIDECAR_SUFFIXES = (".er", ".rules.yaml", ".rules.yml")
"""Rule files found beside a plan `X.<ext>` as `X<suffix>`, applied in this order."""


def sidecar_rule_files(plan_path: str | Path) -> list[Path]:
    """The rule files beside a plan file that apply to it (PNP's plan name: up to the first dot)."""
    path = Path(plan_path)
    stem = path.name.split(".", 1)[0]
    found = []
    for suffix in SIDECAR_SUFFIXES:
        candidate = path.parent / f"{stem}{suffix}"
        if candidate.is_file() and candidate.resolve() != path.resolve():
            found.append(candidate)
    return found


def read_rule_bytes(path: Path) -> bytes:
    """A rule file's bytes, or a located PlanError (missing, too big, binary)."""
    shown = display_path(path)
    try:
        data = path.read_bytes() if path.stat().st_size <= MAX_RULES_BYTES else None
    except OSError as exc:
        raise PlanError(f"cannot read rule file: {exc.strerror or exc}", Location(shown)) from None
    if data is None:
        raise PlanError(f"rule file is over the {MAX_RULES_BYTES // (1024 * 1024)} MB limit", Location(shown))
    if b"\x00" in data[:8192]:
        raise PlanError("binary data, not a rule file", Location(shown, 1, 1))
    return data


def decode_text(data: bytes, source: str) -> str:
    """UTF-8 text (a BOM allowed), or a PlanError at the first bad byte's line."""
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise PlanError(f"not UTF-8 text (byte 0x{data[exc.start]:02x})", Location(source, line)) from None


def parse_rules_file(path: str | Path) -> list[Rule]:
    """The rules of a `.er`, `.yaml` or `.yml` file."""
    path = Path(path)
    shown = display_path(path)
    suffix = path.suffix.lower()
    if suffix not in (".er", ".yaml", ".yml"):
        raise PlanError(f"unknown rule file format {suffix or '(no extension)'!r}; expected .er, .yaml or .yml", Location(shown))
    data = read_rule_bytes(path)
    if suffix == ".er":
        return parse_er(decode_text(data, shown), shown)
    return parse_rules_yaml(data, shown)
