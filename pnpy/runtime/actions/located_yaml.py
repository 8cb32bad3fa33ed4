"""Moved: the located-YAML reader is `pnpy.core.located_yaml`. These names stay importable from
here for the branches in flight (issue 12); import them from `pnpy.core.located_yaml`."""

from __future__ import annotations

from pnpy.core.located_yaml import Node, YamlLocError, load_located

__all__ = ["Node", "YamlLocError", "load_located"]
