"""A plot of predicted engagement over time (matplotlib's Agg canvas, no display needed).

The bands mark the paper's levels: LOW (0, 1/3], MEDIUM (1/3, 2/3], HIGH (2/3, 1]. Unknown
samples are gaps in the line.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from pnpy.core.levels import HIGH, LEVEL_BINS, LOW, MEDIUM
from pnpy.engagement.base import EngagementSample
from pnpy.engagement.errors import EngagementError


def require_matplotlib() -> None:
    """Fail early, before a long prediction, when plots cannot be drawn."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise EngagementError(
            "matplotlib", "not installed; plots need it: pip install 'pnpy[report]'"
        ) from None


def plot_samples(samples: Sequence[EngagementSample], out: str | Path, title: str = "") -> Path:
    """Write a PNG of the samples."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    path = Path(out)
    figure = Figure(figsize=(8, 3), dpi=100)
    FigureCanvasAgg(figure)
    ax = figure.add_subplot(1, 1, 1)
    colours = {LOW: "#f4cccc", MEDIUM: "#cfe2f3", HIGH: "#d9ead3"}
    for label, (low, high) in LEVEL_BINS.items():
        colour = colours[label]
        ax.axhspan(low, high, color=colour, alpha=0.6, lw=0)
        ax.text(
            1.005,
            (low + high) / 2,
            label,
            transform=ax.get_yaxis_transform(),
            va="center",
            fontsize=8,
        )
    times = [s.t for s in samples]
    values = [float("nan") if s.value is None else s.value for s in samples]
    ax.plot(times, values, color="black", lw=1.2)
    ax.set_ylim(0, 1)
    if times:
        ax.set_xlim(min(times), max(max(times), min(times) + 1e-6))
    ax.set_xlabel("time (s)")
    ax.set_ylabel("engagement")
    if title:
        ax.set_title(title)
    figure.tight_layout()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        figure.savefig(path, format="png")
    except OSError as exc:
        raise EngagementError(path, f"cannot write plot: {exc.strerror or exc}") from None
    return path
