"""Reports of a museum study from its episode store: the paper's tables and figures.

`pnpy.report.metrics` computes the numbers, `pnpy.report.figures` draws them (matplotlib,
imported only when drawing). `python -m pnpy.report STORE --out DIR` does both.
"""

from pnpy.report.figures import format_table, write_figures
from pnpy.report.metrics import (
    Exploration,
    PhaseStats,
    ReportError,
    continuation_share,
    describe_more_share,
    exploration,
    explored_per_week,
    load_tours,
    phase_table,
    relative_change,
    weekly_series,
)

__all__ = [
    "Exploration",
    "PhaseStats",
    "ReportError",
    "continuation_share",
    "describe_more_share",
    "explored_per_week",
    "exploration",
    "format_table",
    "load_tours",
    "phase_table",
    "relative_change",
    "weekly_series",
    "write_figures",
]
