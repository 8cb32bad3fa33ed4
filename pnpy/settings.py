"""Settings files: the choice policy and learning parameters, kept apart from the plans.

A settings file is YAML (safe-loaded) with any of::

    policy: greedy        # static | ucbvi | greedy | random
    sigma: 20             # UCBVI's bonus parameter
    optimistic: true      # untried pairs start at Q = H - h
    seed: 0

Command-line options override it. Plans are never edited to change how choices are made.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import yaml

from pnpy.diagnostics import Location, PlanError

POLICIES = ("static", "ucbvi", "greedy", "random")
"""The choice policies, everywhere one is named (settings, command lines, the ROS node)."""
KEYS = {"policy": str, "sigma": (int, float), "optimistic": bool, "seed": int}


@dataclass
class Settings:
    policy: str = "static"
    sigma: float = 20.0
    optimistic: bool = True
    seed: int = 0


def load_settings(path: str | Path | None) -> Settings:
    """Read a settings file (None: the defaults); one located PlanError for anything wrong."""
    settings = Settings()
    if path is None:
        return settings
    shown = str(path)
    try:
        node = yaml.compose(Path(path).read_text(encoding="utf-8"), Loader=yaml.SafeLoader)
    except OSError as exc:
        raise PlanError(f"cannot read settings file: {exc.strerror}", Location(shown)) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = Location(shown, mark.line + 1, mark.column + 1) if mark else Location(shown)
        raise PlanError(f"settings file is not valid YAML: {getattr(exc, 'problem', exc)}", where) from None
    if node is None:
        return settings
    if not isinstance(node, yaml.MappingNode):
        raise PlanError("a settings file is a mapping of settings", Location(shown, node.start_mark.line + 1, node.start_mark.column + 1))
    for key_node, value_node in node.value:
        where = Location(shown, key_node.start_mark.line + 1, key_node.start_mark.column + 1)
        key = key_node.value
        if key not in KEYS:
            raise PlanError(f"unknown setting {key!r} (settings are {', '.join(KEYS)})", where)
        value = yaml.safe_load(yaml.serialize(value_node))
        if not isinstance(value, KEYS[key]) or (KEYS[key] is int and isinstance(value, bool)):
            raise PlanError(f"setting {key!r} has the wrong type: {value!r}", where)
        if key == "policy" and value not in POLICIES:
            raise PlanError(f"unknown policy {value!r}; choose one of {', '.join(POLICIES)}", where)
        setattr(settings, key, float(value) if key == "sigma" else value)
    return settings
