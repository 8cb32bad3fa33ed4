"""pnpy: Petri Net Plans for robots, with a learning layer (UCBVI) built in.

Each folder is one layer, and a layer imports only from those below it (the order is a test,
tests/test_core_imports.py):

- `pnpy.petri`: place/transition nets, reachability, drawing;
- `pnpy.core`: plans (labels, guards), the executor and its events, executables, the static
  choice policy, clocks, located diagnostics;
- `pnpy.exec_rules`: PNPgen's execution rules, woven into a net; `pnpy.settings`: the one set
  of defaults; `pnpy.engagement`: engagement from the camera (torch, OpenCV when used);
- `pnpy.formats`: plan files (PNML, the YAML language, PNPgen's `.plan`) and their loader;
- `pnpy.tools`: analysis, rendering, dry runs; `pnpy.runtime`: the run loop, actions,
  knowledge, monitors;
- `pnpy.learning`: the MDP of a deployment, UCBVI, learning sessions, the episode store;
- `pnpy.report`: tables and figures from an episode store;
- `pnpy.museum`: the simulated museum study (and its gym environment); `pnpy.ros`: the ROS 2
  bridge (rclpy);
- `pnpy.cli`: the `pnpy` command.

The names below are importable from `pnpy` itself (``from pnpy import load_plan, Executor``);
each is imported on first use, so ``import pnpy`` loads nothing else, and the core imports no
ROS, torch, OpenCV or matplotlib.
"""

from __future__ import annotations

import importlib
from typing import Any

__version__ = "0.1.0"

_PUBLIC: dict[str, str] = {
    # core
    "Plan": "pnpy.core.plan",
    "PlanBuilder": "pnpy.core.plan",
    "Executor": "pnpy.core.executor",
    "ActionEvent": "pnpy.core.executor",
    "Executable": "pnpy.core.executable",
    "StaticChoice": "pnpy.core.choice_defaults",
    "parse_guard": "pnpy.core.guards",
    "VirtualClock": "pnpy.core.clock",
    "WallClock": "pnpy.core.clock",
    "Diagnostic": "pnpy.core.diagnostics",
    "Location": "pnpy.core.diagnostics",
    "PlanError": "pnpy.core.diagnostics",
    # formats
    "load_plan": "pnpy.formats.loader",
    "load_plans": "pnpy.formats.loader",
    "read_pnml": "pnpy.formats.pnml",
    "write_pnml": "pnpy.formats.pnml",
    "read_yaml_plan": "pnpy.formats.yamlplan",
    "read_text_plan": "pnpy.formats.textplan",
    # tools
    "analyse": "pnpy.tools.analysis",
    "dry_run": "pnpy.tools.dryrun",
    "render_plan": "pnpy.tools.render",
    # runtime
    "Runner": "pnpy.runtime.runner",
    "run_plan": "pnpy.runtime.runner",
    "Action": "pnpy.runtime.actions",
    "Param": "pnpy.runtime.actions",
    "bind": "pnpy.runtime.actions",
    "load_bindings": "pnpy.runtime.actions",
    "KnowledgeBase": "pnpy.runtime.knowledge",
    "Monitors": "pnpy.runtime.monitors",
    # learning
    "UCBVI": "pnpy.learning.ucbvi",
    "Deployment": "pnpy.learning.mdp",
    "LearningSession": "pnpy.learning.session",
    "EpisodeStore": "pnpy.learning.store",
    "LearnerConfig": "pnpy.settings",
}
"""Public name -> the module that defines it."""

__all__ = sorted(_PUBLIC)


def __getattr__(name: str) -> Any:
    module = _PUBLIC.get(name)
    if module is None:
        raise AttributeError(f"module 'pnpy' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_PUBLIC))
