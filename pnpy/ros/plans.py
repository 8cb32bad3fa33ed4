"""Finding plans by name in the node's plan folder.

A start request names a plan the way PNP's ``planToExec`` does: ``tour_death`` is the plan of
that name among the plan files of the folder (every instance of a YAML template counts:
``tour.yaml`` gives ``death``, ``tools``...). A path works too (``tours/tour.yaml#death``,
``patrol.pnml``), relative to the folder, then to the working directory. Plans are loaded once
and kept, so every run of a plan is the same net (what the learner's counts refer to); files that
are not plans (data files, broken files) are skipped with a log line.
"""

from __future__ import annotations

import logging
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError, display_path
from pnpy.core.plan import Plan
from pnpy.formats.files import PLAN_EXTENSIONS
from pnpy.formats.loader import load_plans

__all__ = ["PlanFolder"]

log = logging.getLogger("pnpy.ros.plans")

_NOT_PLANS = (".bindings.yaml", ".rules.yaml", ".data.yaml", ".ros.yaml")


class PlanFolder:
    """The plans a node can start (see the module docstring)."""

    def __init__(self, folder: str | Path | None) -> None:
        self.folder = Path(folder) if folder else None
        self._by_name: dict[str, Plan] = {}
        self._by_file: dict[tuple[Path, str], Plan] = {}
        self.scanned = False

    def scan(self) -> list[Plan]:
        """Load every plan file of the folder (once); returns the plans found."""
        if self.scanned:
            return list(self._by_name.values())
        self.scanned = True
        if self.folder is None or not self.folder.is_dir():
            return []
        for path in sorted(self.folder.iterdir()):
            if not path.is_file() or path.suffix.lower() not in PLAN_EXTENSIONS or path.name.endswith(_NOT_PLANS):
                continue
            try:
                plans = self._load_file(path)
            except PlanError as exc:
                log.info("skipping %s: %s", display_path(path), exc)
                continue
            for plan in plans:
                self._by_name.setdefault(plan.name, plan)
        return list(self._by_name.values())

    def add(self, plan: Plan) -> None:
        """Know ``plan`` by name (a plan given on the command line)."""
        self._by_name.setdefault(plan.name, plan)

    def find(self, spec: str) -> Plan:
        """The plan ``spec`` names; `PlanError` if none."""
        spec = spec.strip()
        if not spec:
            raise PlanError("empty plan name", Location("<start request>"))
        path_part, _, instance = spec.partition("#")
        looks_like_path = "#" in spec or "/" in spec or Path(path_part).suffix.lower() in PLAN_EXTENSIONS
        if not looks_like_path:
            self.scan()
            plan = self._by_name.get(spec)
            if plan is None:
                known = ", ".join(sorted(self._by_name)) or "none"
                where = display_path(self.folder) if self.folder else "no plan folder"
                raise PlanError(f"no plan named {spec!r} in {where} (plans: {known})", Location("<start request>"))
            return plan
        path = self._resolve(Path(path_part))
        plans = self._load_file(path)
        if instance:
            for p in plans:
                if p.name == instance:
                    return p
            raise PlanError(
                f"{display_path(path)} has no plan {instance!r} (it has: {', '.join(p.name for p in plans)})",
                Location(display_path(path)),
            )
        if len(plans) > 1:
            raise PlanError(
                f"{display_path(path)} defines {len(plans)} plans: name one, e.g. {path_part}#{plans[0].name}",
                Location(display_path(path)),
            )
        return plans[0]

    def _resolve(self, path: Path) -> Path:
        if not path.is_absolute() and self.folder is not None and (self.folder / path).exists():
            return self.folder / path
        return path

    def _load_file(self, path: Path) -> list[Plan]:
        key = path.resolve()
        cached = [p for (f, _), p in self._by_file.items() if f == key]
        if cached:
            return cached
        plans = load_plans(path)
        for p in plans:
            self._by_file[(key, p.name)] = p
            self._by_name.setdefault(p.name, p)
        return plans
