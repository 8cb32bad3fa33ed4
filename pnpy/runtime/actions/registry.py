"""Finding action classes by name.

A reference to an implementation takes one of three forms:

* ``package.module:Class`` -- an importable module and an attribute in it (``module`` may also be
  the name of a file in an actions folder: ``demo:Say``);
* ``module.action`` -- the action named ``action`` in ``module.py`` of an actions folder
  (``demo.say``);
* ``action`` -- a bare name, looked up in every actions folder module and in the ``pnpy.actions``
  entry-point group of installed packages; two different classes with that name is an error.

An *actions folder* is a directory of Python modules (``actions/`` of the project or plan). Its
modules are loaded by path, on first need; the action classes of a module are the `Action`
subclasses it defines, named by `default_action_name` (``class Goto`` -> ``goto``).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import inspect
import logging
import sys
import traceback
from collections.abc import Iterable
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from types import ModuleType

from pnpy.core.diagnostics import Location, display_path
from pnpy.runtime.actions.api import Action, ThreadedAction, default_action_name

__all__ = ["ENTRY_POINT_GROUP", "Registry", "RegistryError", "find_actions_dirs"]

ENTRY_POINT_GROUP = "pnpy.actions"
log = logging.getLogger("pnpy.actions.registry")

_BASES = (Action, ThreadedAction)


class RegistryError(LookupError):
    """A reference that names no action class (or several); ``location`` when a file is at fault."""

    def __init__(self, message: str, location: Location | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.location = location


def find_actions_dirs(*starts: Path | None) -> list[Path]:
    """The ``actions/`` folders that serve plans and bindings at ``starts``.

    From each start directory upwards, the first ``actions/`` found (stopping at a project
    root: a folder holding ``pyproject.toml`` or ``.git``), then ``./actions``; no repeats.
    """
    found: list[Path] = []
    candidates: list[Path] = []
    for start in starts:
        if start is None:
            continue
        d = start.resolve()
        while True:
            if (d / "actions").is_dir():
                candidates.append(d / "actions")
                break
            if (d / "pyproject.toml").exists() or (d / ".git").exists() or d.parent == d:
                break
            d = d.parent
    candidates.append(Path.cwd() / "actions")
    for c in candidates:
        if c.is_dir() and c.resolve() not in found:
            found.append(c.resolve())
    return found


def _is_action_class(obj: object) -> bool:
    return inspect.isclass(obj) and issubclass(obj, Action) and obj not in _BASES


class Registry:
    """Resolves implementation references to `Action` classes (results are cached)."""

    def __init__(self, actions_dirs: Iterable[Path] = (), use_entry_points: bool = True) -> None:
        self.actions_dirs = [Path(d) for d in actions_dirs]
        self.use_entry_points = use_entry_points
        self._modules: dict[str, ModuleType] = {}
        self._cache: dict[str, type[Action]] = {}

    # -- public ---------------------------------------------------------------------------

    def resolve(self, ref: str) -> type[Action]:
        """The action class ``ref`` names, or `RegistryError` saying what was looked at."""
        ref = ref.strip()
        if ref in self._cache:
            return self._cache[ref]
        if not ref:
            raise RegistryError("empty implementation reference")
        if ":" in ref:
            cls = self._by_attribute(ref)
        elif "." in ref:
            cls = self._by_module_action(ref)
        else:
            cls = self._by_name(ref)
        self._cache[ref] = cls
        return cls

    def available(self) -> dict[str, str]:
        """Every action name the folders and entry points offer -> where it comes from."""
        names: dict[str, str] = {}
        for path in self._module_files():
            try:
                module = self._load_file(path)
            except RegistryError:
                continue
            for name in self._actions_of(module):
                names.setdefault(name, f"{path.stem}.{name} ({path})")
        for ep in self._entry_points():
            names.setdefault(ep.name, f"entry point {ep.value}")
        return names

    # -- the three forms ------------------------------------------------------------------

    def _by_attribute(self, ref: str) -> type[Action]:
        module_name, _, attr = ref.partition(":")
        if not module_name or not attr:
            raise RegistryError(f"{ref!r}: expected package.module:Class")
        module = self._folder_module(module_name) if "." not in module_name else None
        if module is None:
            try:
                module = importlib.import_module(module_name)
            except ImportError as exc:
                raise RegistryError(f"{ref!r}: cannot import {module_name!r}: {exc}") from None
            except Exception as exc:  # a module that raises while importing
                raise RegistryError(f"{ref!r}: importing {module_name!r} raised {exc!r}") from None
        obj: object = module
        for part in attr.split("."):
            obj = getattr(obj, part, None)
            if obj is None:
                raise RegistryError(f"{ref!r}: module {module_name!r} has no attribute {attr!r}")
        return self._check_class(obj, ref)

    def _by_module_action(self, ref: str) -> type[Action]:
        module_name, _, action = ref.rpartition(".")
        module = self._folder_module(module_name)
        if module is None:
            where = ", ".join(display_path(d) for d in self.actions_dirs) or "none"
            raise RegistryError(
                f"{ref!r}: no module {module_name!r} in the actions folders ({where});"
                " for an installed class write package.module:Class"
            )
        actions = self._actions_of(module)
        if action not in actions:
            known = ", ".join(sorted(actions)) or "none"
            raise RegistryError(f"{ref!r}: module {module_name!r} has no action {action!r} (it has: {known})")
        return actions[action]

    def _by_name(self, name: str) -> type[Action]:
        found: dict[type[Action], str] = {}
        for path in self._module_files():
            module = self._load_file(path)
            cls = self._actions_of(module).get(name)
            if cls is not None:
                found.setdefault(cls, f"{path.stem}.{name}")
        for ep in self._entry_points():
            if ep.name != name:
                continue
            try:
                obj = ep.load()
            except Exception as exc:
                raise RegistryError(f"entry point {name!r} ({ep.value}) does not load: {exc!r}") from None
            found.setdefault(self._check_class(obj, f"entry point {ep.value}"), f"entry point {ep.value}")
        if not found:
            where = ", ".join(display_path(d) for d in self.actions_dirs) or "no actions folder"
            raise RegistryError(
                f"no action implementation named {name!r} (looked in {where} and the"
                f" {ENTRY_POINT_GROUP!r} entry points)"
            )
        if len(found) > 1:
            raise RegistryError(f"action name {name!r} is ambiguous: {', '.join(found.values())}; name one")
        return next(iter(found))

    # -- helpers ----------------------------------------------------------------------------

    def _check_class(self, obj: object, ref: str) -> type[Action]:
        if not _is_action_class(obj):
            raise RegistryError(f"{ref!r} is {obj!r}, not a subclass of pnpy.runtime.actions.Action")
        return obj  # type: ignore[return-value]

    def _entry_points(self) -> list[EntryPoint]:
        if not self.use_entry_points:
            return []
        try:
            return list(entry_points(group=ENTRY_POINT_GROUP))
        except Exception:  # a broken installed distribution must not stop a run
            log.warning("could not read the %s entry points", ENTRY_POINT_GROUP, exc_info=True)
            return []

    def _module_files(self) -> list[Path]:
        files: list[Path] = []
        for d in self.actions_dirs:
            if d.is_dir():
                files.extend(p for p in sorted(d.glob("*.py")) if not p.name.startswith("_"))
        return files

    def _folder_module(self, name: str) -> ModuleType | None:
        for d in self.actions_dirs:
            path = d / f"{name}.py"
            if path.is_file():
                return self._load_file(path)
        return None

    def _load_file(self, path: Path) -> ModuleType:
        key = str(path.resolve())
        if key in self._modules:
            return self._modules[key]
        digest = hashlib.sha1(str(path.parent.resolve()).encode()).hexdigest()[:8]
        mod_name = f"_pnpy_actions_{digest}_{path.stem}"
        if mod_name in sys.modules:
            self._modules[key] = sys.modules[mod_name]
            return sys.modules[mod_name]
        spec = importlib.util.spec_from_file_location(mod_name, path)
        if spec is None or spec.loader is None:
            raise RegistryError("cannot load as a Python module", Location(display_path(path)))
        module = importlib.util.module_from_spec(spec)
        sys.modules[mod_name] = module
        try:
            spec.loader.exec_module(module)
        except SyntaxError as exc:
            sys.modules.pop(mod_name, None)
            raise RegistryError(f"syntax error: {exc.msg}", Location(display_path(path), exc.lineno, exc.offset)) from None
        except Exception as exc:
            sys.modules.pop(mod_name, None)
            line = None
            for frame in traceback.extract_tb(exc.__traceback__):
                if Path(frame.filename).resolve() == path.resolve():
                    line = frame.lineno
            log.debug("actions module %s failed to import", path, exc_info=True)
            raise RegistryError(f"actions module raised {exc!r} while importing", Location(display_path(path), line)) from None
        self._modules[key] = module
        return module

    @staticmethod
    def _actions_of(module: ModuleType) -> dict[str, type[Action]]:
        """The action classes a module defines, by registry name."""
        out: dict[str, type[Action]] = {}
        for attr, obj in vars(module).items():
            if attr.startswith("_") or not _is_action_class(obj) or obj.__module__ != module.__name__:
                continue
            out.setdefault(default_action_name(obj), obj)
        return out
