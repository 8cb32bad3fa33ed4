"""The core imports no ROS, torch or OpenCV: those sit behind optional extras, loaded lazily."""

from __future__ import annotations

import subprocess
import sys

CORE = [
    "pnpy.petri.net", "pnpy.petri.reachability", "pnpy.core.plan", "pnpy.formats.loader", "pnpy.formats.pnml", "pnpy.formats.yamlplan",
    "pnpy.exec_rules", "pnpy.core.executor", "pnpy.runtime.runner", "pnpy.runtime.actions", "pnpy.runtime.knowledge.kb", "pnpy.runtime.monitors",
    "pnpy.learning", "pnpy.learning.session", "pnpy.learning.store", "pnpy.museum.study", "pnpy.museum.sim",
    "pnpy.report.metrics", "pnpy.engagement", "pnpy.ros", "pnpy.cli",
]


def test_core_and_the_command_line_import_no_heavy_extra() -> None:
    code = (
        "import importlib, sys\n"
        f"for m in {CORE!r}: importlib.import_module(m)\n"
        "from pnpy.cli import build_parser; build_parser()\n"
        "from pnpy.formats.loader import load_plan; from pnpy.tools.dryrun import dry_run\n"
        "dry_run(load_plan('plans/museum/tour.yaml#art'), 50)\n"
        "heavy = sorted(m for m in ('rclpy', 'torch', 'cv2', 'gymnasium', 'matplotlib') if m in sys.modules)\n"
        "print(','.join(heavy))\n"
    )
    from conftest import ROOT

    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == ""
