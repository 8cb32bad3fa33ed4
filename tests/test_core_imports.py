"""pnpy's layers, and what the core imports.

Each folder of pnpy is one layer, and a layer imports only from the layers below it. `LAYERS`
declares the order, lowest first; the folders of one rank are independent of each other (no
import either way). The check reads every import statement from the source (tests/helpers/
imports.py): those at module level and, stricter than the layering needs, those inside
functions and under `if TYPE_CHECKING:` too, so a lazily imported optional part does not
climb the layers either. Only the top-level facade `pnpy/__init__.py` may name any layer, and it
does so by string, lazily.

The core imports no ROS, torch, OpenCV, gymnasium, matplotlib or aiohttp: those sit behind
optional extras, loaded only when used (aiohttp by pnpy.viewer.server alone, when it serves).
"""

from __future__ import annotations

import subprocess
import sys

from tests.helpers import ROOT
from tests.helpers.imports import edges, module_files

LAYERS: list[tuple[str, ...]] = [
    ("pnpy.petri",),  # nets, reachability, drawing
    ("pnpy.core",),  # plans, guards, the executor and its events, executables, clocks, diagnostics
    ("pnpy.exec_rules", "pnpy.settings", "pnpy.engagement"),  # execution rules; the defaults; camera engagement
    ("pnpy.formats",),  # plan files: PNML, the YAML language, PNPgen text plans, the loader
    ("pnpy.tools", "pnpy.runtime"),  # analysis, render, dry run; the run loop, actions, knowledge, monitors
    ("pnpy.learning", "pnpy.viewer"),  # MDP, UCBVI, sessions, the episode store; the live web viewer
    ("pnpy.report",),  # tables and figures from a store
    ("pnpy.museum", "pnpy.ros"),  # the simulated study; the ROS 2 bridge
    ("pnpy.cli",),  # the pnpy command
]
FACADE = "pnpy"
"""pnpy/__init__.py: the public names, imported lazily from every layer."""


def layer_of(module: str) -> tuple[int, str] | None:
    """(rank, folder) of a module, or None for one no layer holds."""
    for rank, folders in enumerate(LAYERS):
        for folder in folders:
            if module == folder or module.startswith(folder + "."):
                return rank, folder
    return None


def test_every_module_is_in_a_layer() -> None:
    homeless = [m for m in module_files() if m != FACADE and layer_of(m) is None]
    assert not homeless, f"modules in no layer of LAYERS: {homeless}"
    folders = [folder for group in LAYERS for folder in group]
    assert all(f in module_files() for f in folders), "a layer names a folder that is not there"


def test_imports_point_down_the_layers() -> None:
    wrong = []
    for edge in edges():
        if edge.source == FACADE:
            continue
        if edge.target == FACADE:
            wrong.append(f"{edge}: imports the facade, import the defining module instead")
            continue
        (rank_from, folder_from), (rank_to, folder_to) = layer_of(edge.source), layer_of(edge.target)  # type: ignore[misc]
        if folder_from == folder_to:
            continue
        if rank_to > rank_from:
            wrong.append(f"{edge}: {folder_from} is below {folder_to}")
        elif rank_to == rank_from:
            wrong.append(f"{edge}: {folder_from} and {folder_to} are one rank, independent of each other")
    assert not wrong, "imports that do not point down:\n" + "\n".join(wrong)


def test_the_facade_names_real_public_objects_and_loads_nothing_on_import() -> None:
    code = (
        "import sys, pnpy\n"
        "print(sorted(m for m in sys.modules if m.startswith('pnpy.')))\n"
        "missing = [n for n in pnpy.__all__ if getattr(pnpy, n, None) is None]\n"
        "print(missing)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    loaded, missing = proc.stdout.splitlines()
    assert loaded == "[]" and missing == "[]"


CORE = [
    "pnpy.petri.net", "pnpy.petri.reachability", "pnpy.core.plan", "pnpy.formats.loader", "pnpy.formats.pnml",
    "pnpy.formats.yamlplan", "pnpy.formats.textplan", "pnpy.exec_rules", "pnpy.core.executor", "pnpy.tools.analysis",
    "pnpy.tools.dryrun", "pnpy.tools.render", "pnpy.runtime.runner", "pnpy.runtime.actions",
    "pnpy.runtime.knowledge.kb", "pnpy.runtime.monitors", "pnpy.settings", "pnpy.learning", "pnpy.learning.session",
    "pnpy.learning.store", "pnpy.museum.study", "pnpy.museum.sim", "pnpy.report.metrics", "pnpy.engagement",
    "pnpy.ros", "pnpy.cli",
    "pnpy.viewer", "pnpy.viewer.state", "pnpy.viewer.live", "pnpy.viewer.replay", "pnpy.viewer.drawing",
    "pnpy.viewer.server", "pnpy.cli.view",
]


def test_core_and_the_command_line_import_no_heavy_extra() -> None:
    code = (
        "import importlib, sys\n"
        f"for m in {CORE!r}: importlib.import_module(m)\n"
        "import pnpy\n"
        "for name in pnpy.__all__: getattr(pnpy, name)\n"
        "from pnpy.cli import build_parser; build_parser()\n"
        "from pnpy.formats.loader import load_plan; from pnpy.tools.dryrun import dry_run\n"
        "dry_run(load_plan('plans/museum/tour.yaml#art'), 50)\n"
        "heavy = sorted(m for m in ('rclpy', 'torch', 'cv2', 'gymnasium', 'matplotlib', 'aiohttp') if m in sys.modules)\n"
        "print(','.join(heavy))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""
