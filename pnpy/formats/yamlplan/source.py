"""Plan-side YAML files: the data files a plan refers to. The reader itself (limits, checks,
located errors) is `pnpy.core.located_yaml`, shared with every other YAML file pnpy reads;
its names are re-exported here for the plan compiler."""

from __future__ import annotations

from pathlib import Path

import yaml

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.located_yaml import (  # re-exported (__all__)
    CORE_TAGS,
    MAX_DEPTH,
    MAX_EXPANDED_CHARS,
    MAX_FILE_BYTES,
    MAX_NODES,
    STANDARD_TAG,
    check_tree,
    fail,
    parse_yaml,
)

__all__ = [
    "CORE_TAGS",
    "MAX_DEPTH",
    "MAX_EXPANDED_CHARS",
    "MAX_FILE_BYTES",
    "MAX_NODES",
    "STANDARD_TAG",
    "check_tree",
    "fail",
    "parse_yaml",
    "read_data_file",
]


def read_data_file(path: Path, shown: str, where: yaml.Node) -> yaml.Node:
    """A YAML file a plan refers to (data, instances): parsed and checked like a plan."""
    if not path.is_file():
        raise fail(f"no such file: {shown}", where)
    if path.stat().st_size > MAX_FILE_BYTES:
        raise fail(f"{shown} is over the {MAX_FILE_BYTES >> 20} MB limit", where)
    node = parse_yaml(path.read_bytes(), shown)
    if node is None:
        raise PlanError("empty file", Location(shown, 1, 1))
    return node
