"""Bindings files: which implementation runs each action of a plan, with which defaults.

```yaml
timeout: 120                 # default timeout (s) of every action bound here
actions_dir: ../actions      # optional (str or list), relative to this file
actions:
  say_hello:                 # an exact executable name ...
    impl: demo.say
    params: {text: "Hello!"}
    timeout: 10
  goto_*: demo.goto          # ... or a glob; the short form is just the implementation
  wait_*: {impl: demo.wait}
conditions:                  # optional: the knowledge base's starting point
  closed_world: false        # true: atoms nobody knows are false instead of unknown
  fluents: {obstacle: false}
```

An action name matches its exact key first, else the first glob (in file order) that matches
it; a name no key matches is looked up in the registry by its action part (``goto_A`` ->
``goto``). Every mistake is a `BindingError` at the file:line:col it was written.
"""

from __future__ import annotations

import fnmatch
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pnpy.core.diagnostics import Location, PlanError, display_path
from pnpy.core.located_yaml import Node, YamlLocError, load_located

if TYPE_CHECKING:
    from pnpy.runtime.actions.api import Action

__all__ = ["BindingEntry", "BindingError", "Bindings", "ConditionsConfig", "load_bindings", "parse_bindings"]

MAX_BINDINGS_BYTES = 1024 * 1024
_TOP_KEYS = {"actions", "timeout", "actions_dir", "conditions"}
_ENTRY_KEYS = {"impl", "params", "timeout"}
_CONDITION_KEYS = {"closed_world", "fluents"}


class BindingError(PlanError):
    """A bindings file, or the binding of a plan to it, that is wrong; one located line."""


@dataclass
class BindingEntry:
    """One key of ``actions:``: an exact name or a glob, with its implementation and defaults."""

    pattern: str
    impl: str | None
    params: dict[str, Any]
    timeout: float | None
    location: Location
    impl_location: Location
    param_locations: dict[str, Location] = field(default_factory=dict)

    @property
    def is_glob(self) -> bool:
        return any(ch in self.pattern for ch in "*?[")


@dataclass
class ConditionsConfig:
    """The ``conditions:`` section: the knowledge base's policy and starting fluents."""

    closed_world: bool = False
    fluents: dict[str, bool | None] = field(default_factory=dict)


@dataclass
class Bindings:
    """A parsed bindings file (or one built in code: ``Bindings.of({"say_*": Say})``)."""

    entries: list[BindingEntry] = field(default_factory=list)
    timeout: float | None = None
    actions_dirs: list[Path] = field(default_factory=list)
    conditions: ConditionsConfig = field(default_factory=ConditionsConfig)
    source: str = "<bindings>"
    classes: dict[str, type[Action]] = field(default_factory=dict)
    """impl reference -> class, for bindings made in code (skips the registry)."""

    def match(self, name: str) -> BindingEntry | None:
        """The entry for executable ``name``: its exact key, else the first matching glob."""
        for e in self.entries:
            if not e.is_glob and e.pattern == name:
                return e
        for e in self.entries:
            if e.is_glob and fnmatch.fnmatchcase(name, e.pattern):
                return e
        return None

    @classmethod
    def of(
        cls,
        mapping: dict[str, Any],
        timeout: float | None = None,
        params: dict[str, dict[str, Any]] | None = None,
    ) -> Bindings:
        """Bindings from code: pattern -> Action class or reference string (plus params by pattern)."""
        out = cls(timeout=timeout, source="<code>")
        for pattern, impl in mapping.items():
            ref = impl if isinstance(impl, str) else f"<code>:{impl.__module__}.{impl.__qualname__}"
            if not isinstance(impl, str):
                out.classes[ref] = impl
            loc = Location("<code>")
            out.entries.append(BindingEntry(pattern, ref, dict((params or {}).get(pattern, {})), None, loc, loc))
        return out


def read_bindings_text(path: str | Path) -> tuple[str, str, Path]:
    """A bindings file's text, the path as shown in messages, and its folder; `BindingError`
    (located) when it cannot be read. Shared by every reader of bindings files."""
    path = Path(path)
    shown = display_path(path)
    try:
        if path.stat().st_size > MAX_BINDINGS_BYTES:
            raise BindingError("bindings file is over 1 MB", Location(shown))
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise BindingError("no such bindings file", Location(shown)) from None
    except IsADirectoryError:
        raise BindingError("is a directory, not a bindings file", Location(shown)) from None
    except UnicodeDecodeError:
        raise BindingError("not a UTF-8 text file", Location(shown, 1, 1)) from None
    except OSError as exc:
        raise BindingError(f"cannot read bindings file: {exc.strerror}", Location(shown)) from None
    return text, shown, path.resolve().parent


def load_bindings(path: str | Path) -> Bindings:
    """Read a bindings file; `BindingError` (located) for anything wrong with it."""
    text, shown, base = read_bindings_text(path)
    return parse_bindings(text, shown, base=base)


def parse_bindings(text: str, source: str = "<bindings>", base: Path | None = None) -> Bindings:
    """Parse bindings YAML text; relative ``actions_dir`` paths are taken from ``base``."""
    try:
        root = load_located(text, source)
    except YamlLocError as exc:
        raise BindingError(exc.message, exc.location) from None
    if root is None:
        raise BindingError("empty bindings file: expected an 'actions:' mapping", Location(source, 1, 1))
    if not root.is_mapping:
        raise BindingError("a bindings file is a mapping with an 'actions:' key", root.loc)
    top: dict[str, Node] = root.value
    if "ros" in top:
        raise BindingError(
            "this bindings file has a ros: section: run it with `pnpy ros run PLAN --bindings FILE`",
            top["ros"].key_loc or top["ros"].loc,
        )
    no_unknown(top, _TOP_KEYS, "bindings file")
    out = Bindings(source=source)
    if "timeout" in top:
        out.timeout = _timeout(top["timeout"])
    if "actions_dir" in top:
        node = top["actions_dir"]
        items = node.value if isinstance(node.value, list) else [node]
        for item in items:
            if not isinstance(item.value, str) or not item.value:
                raise BindingError("actions_dir must be a folder path or a list of them", item.loc)
            d = Path(item.value)
            if not d.is_absolute() and base is not None:
                d = base / d
            if not d.is_dir():
                raise BindingError(f"actions_dir {item.value!r} is not a folder", item.loc)
            out.actions_dirs.append(d.resolve())
    if "actions" not in top:
        raise BindingError("missing 'actions:' mapping (action name or glob -> implementation)", root.loc)
    actions = top["actions"]
    if actions.value is None:
        actions = Node({}, actions.loc)
    if not actions.is_mapping:
        raise BindingError("'actions:' must map action names or globs to implementations", actions.loc)
    for pattern, node in actions.value.items():
        out.entries.append(_entry(pattern, node))
    if "conditions" in top:
        out.conditions = _conditions(top["conditions"])
    return out


def _entry(pattern: str, node: Node) -> BindingEntry:
    key_loc = node.key_loc or node.loc
    if not pattern.strip():
        raise BindingError("empty action name", key_loc)
    if isinstance(node.value, str):
        return BindingEntry(pattern, _impl(node), {}, None, key_loc, node.loc)
    if node.value is None:
        return BindingEntry(pattern, None, {}, None, key_loc, key_loc)
    if not node.is_mapping:
        raise BindingError(
            f"binding of {pattern!r} must be an implementation reference or a mapping with impl/params/timeout",
            node.loc,
        )
    fields: dict[str, Node] = node.value
    no_unknown(fields, _ENTRY_KEYS, f"binding of {pattern!r}")
    impl = _impl(fields["impl"]) if "impl" in fields else None
    impl_loc = fields["impl"].loc if "impl" in fields else key_loc
    params: dict[str, Any] = {}
    locs: dict[str, Location] = {}
    if "params" in fields:
        pnode = fields["params"]
        if pnode.value is not None:
            if not pnode.is_mapping:
                raise BindingError("params must be a mapping of parameter names to values", pnode.loc)
            for name, value in pnode.value.items():
                params[name] = value.plain()
                locs[name] = value.loc
    timeout = _timeout(fields["timeout"]) if "timeout" in fields else None
    return BindingEntry(pattern, impl, params, timeout, key_loc, impl_loc, locs)


def _impl(node: Node) -> str:
    if not isinstance(node.value, str) or not node.value.strip():
        raise BindingError("impl must be a reference: action, module.action or package.module:Class", node.loc)
    return node.value.strip()


def _timeout(node: Node) -> float:
    value = node.value
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise BindingError(f"timeout must be a positive number of seconds (.inf for none), got {value!r}", node.loc)
    return float(value)


def _conditions(node: Node) -> ConditionsConfig:
    if not node.is_mapping:
        raise BindingError("conditions must be a mapping (closed_world, fluents)", node.loc)
    fields: dict[str, Node] = node.value
    no_unknown(fields, _CONDITION_KEYS, "conditions")
    cfg = ConditionsConfig()
    if "closed_world" in fields:
        if not isinstance(fields["closed_world"].value, bool):
            raise BindingError("closed_world must be true or false", fields["closed_world"].loc)
        cfg.closed_world = fields["closed_world"].value
    if "fluents" in fields:
        fnode = fields["fluents"]
        if not fnode.is_mapping:
            raise BindingError("fluents must map names to true, false or null (unknown)", fnode.loc)
        for name, value in fnode.value.items():
            if value.value is not None and not isinstance(value.value, bool):
                raise BindingError(f"fluent {name!r} must be true, false or null, got {value.value!r}", value.loc)
            cfg.fluents[name] = value.value
    return cfg


def no_unknown(fields: dict[str, Node], allowed: set[str], what: str) -> None:
    """A BindingError at the first key of `fields` not in `allowed` (shared with the ``ros:`` section)."""
    for key, node in fields.items():
        if key not in allowed:
            raise BindingError(
                f"unknown key {key!r} in {what} (allowed: {', '.join(sorted(allowed))})", node.key_loc or node.loc
            )
