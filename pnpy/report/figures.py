"""Figures and a plain-text table of a museum study, like the paper's (section V).

`write_figures(store, out_dir)` writes PNGs with matplotlib's Agg canvas (no display needed,
imported only when called); `format_table(stats)` renders `phase_table` as text with the
changes relative to the static phase and, when given, the exploration share.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from pnpy.core.levels import HIGH, LEVELS, LOW, MEDIUM
from pnpy.learning.store import EpisodeStore
from pnpy.report.metrics import (
    Exploration,
    PhaseStats,
    ReportError,
    Share,
    Tours,
    WeekStats,
    continuation_share,
    describe_more_share,
    load_tours,
    relative_change,
    weekly_series,
)

if TYPE_CHECKING:  # matplotlib is imported only when a figure is drawn
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["format_table", "write_figures"]

#: The paper's colours: red LOW, blue MEDIUM, green HIGH.
LEVEL_COLOURS = {LOW: "#d62728", MEDIUM: "#1f77b4", HIGH: "#2ca02c"}
LEARNING_SHADE = "#cfe2f3"


def _pct(x: float | None, signed: bool = False) -> str:
    if x is None:
        return "-"
    return f"{x:+.1f}%" if signed else f"{100 * x:.1f}%"


def format_table(
    stats: Mapping[str, PhaseStats], exploration: Exploration | None = None, baseline: str = "static"
) -> str:
    """A plain-text table per phase, each phase's change against `baseline`, and exploration."""
    if not stats:
        return "no finished tours in the store"
    w = max(14, max(len(p) for p in stats) + 2)
    header = f"{'phase':<{w}}{'tours':>7}{'exhibits':>10}{'completed':>11}{'ended':>8}{'engagement':>12}{'aborted':>9}"
    lines = [header, "-" * len(header)]
    for phase, s in stats.items():
        eng = "-" if s.engagement_mean is None else f"{s.engagement_mean:.3f}"
        done = _pct(s.completion_rate) if s.tours else "-"
        ended = _pct(s.ended_rate) if s.tours else "-"
        lines.append(f"{phase:<{w}}{s.tours:>7}{s.exhibits_mean:>10.2f}{done:>11}{ended:>8}{eng:>12}{s.aborted:>9}")
    if baseline in stats:
        changes = [(p, relative_change(stats, p, baseline)) for p in stats if p != baseline]
        if changes:
            lines.append("")
            lines.append(f"change against {baseline}:")
            for phase, c in changes:
                lines.append(
                    f"  {phase:<{w - 2}} exhibits {_pct(c['exhibits'], True):>8}   completion {_pct(c['completion'], True):>8}"
                    f"   engagement {_pct(c['engagement'], True):>8}"
                )
    lines.append("")
    lines.append("completed: ended after every exhibit of the tour (the paper's tour success); ended: reached endTour")
    if exploration is not None:
        lines.append("")
        share = exploration.share
        of = f" of {exploration.admissible} admissible ({_pct(share)})" if share is not None else ""
        lines.append(f"explored state-action pairs: {exploration.visited}{of}")
    return "\n".join(lines)


# ------------------------------------------------------------------------------ plots


def _figure(width: float, height: float) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=100)
    FigureCanvasAgg(fig)
    return fig


def _save(fig: Figure, path: Path, layout: bool = True) -> Path:
    if layout:
        fig.tight_layout()
    try:
        fig.savefig(path, format="png")
    except OSError as exc:
        raise ReportError(f"{path}: cannot write figure: {exc.strerror or exc}") from None
    return path


def _runs(weeks: Sequence[WeekStats], phase: str) -> list[tuple[int, int]]:
    """Contiguous (first, last) week ranges whose phase is `phase`."""
    runs: list[tuple[int, int]] = []
    for w in weeks:
        if w.phase != phase:
            continue
        if runs and w.week == runs[-1][1] + 1:
            runs[-1] = (runs[-1][0], w.week)
        else:
            runs.append((w.week, w.week))
    return runs


def _broken(weeks: Sequence[WeekStats], values: Sequence[float | None]) -> tuple[list[float], list[float]]:
    """x, y with NaN between weeks that are not consecutive (gaps: robot not operating)."""
    xs: list[float] = []
    ys: list[float] = []
    for i, (w, v) in enumerate(zip(weeks, values)):
        if i and w.week != weeks[i - 1].week + 1:
            xs.append(w.week - 0.5)
            ys.append(float("nan"))
        xs.append(w.week)
        ys.append(float("nan") if v is None else v)
    return xs, ys


def _weekly_figure(
    weeks: Sequence[WeekStats],
    path: Path,
    marks: Sequence[tuple[float, str]] = (),
    learning_phases: Collection[str] = ("learning",),
) -> Path:
    from matplotlib.patches import Patch

    fig = _figure(9, 14)
    panels: list[tuple[str, str, Sequence[float | None], str]] = [
        ("(a) tours per week", "tours", [float(w.tours) for w in weeks], "bar"),
        ("(b) exhibits visited per tour", "exhibits", [w.exhibits_mean for w in weeks], "line"),
        ("(c) tours completed (every exhibit)", "completed (%)", [100 * w.completion_rate for w in weeks], "line"),
        ("(d) engagement during tours", "mean engagement", [w.engagement_mean for w in weeks], "line"),
        (
            "(e) change of engagement level between consecutive actions",
            "mean change (levels)",
            [w.engagement_change for w in weeks],
            "line",
        ),
    ]
    learning = sorted(run for phase in learning_phases for run in _runs(weeks, phase))
    axes = fig.subplots(len(panels) + 1, 1, sharex=True)
    for ax in axes:
        for first, last in learning:
            ax.axvspan(first - 0.5, last + 0.5, color=LEARNING_SHADE, lw=0, zorder=0)
        for week, _ in marks:
            ax.axvline(week, color="#b35806", lw=1.2, ls="--", zorder=3)
    for week, label in marks:
        axes[0].annotate(label, (week, 1.0), xycoords=("data", "axes fraction"), xytext=(3, -10),
                         textcoords="offset points", fontsize=7, color="#b35806", va="top")
    for ax, (title, ylabel, values, style) in zip(axes, panels):
        if style == "bar":
            ax.bar([w.week for w in weeks], values, color="#555555", width=0.8, zorder=2)
        else:
            xs, ys = _broken(weeks, values)
            ax.plot(xs, ys, color="black", marker="o", ms=3, lw=1.2, zorder=2)
        ax.set_title(title, fontsize=10, loc="left")
        ax.set_ylabel(ylabel)
        ax.grid(axis="y", alpha=0.3)
    axes[4].axhline(0.0, color="grey", lw=0.8)
    shares = axes[5]
    series = (("up", "change_up", "#2ca02c"), ("same", "change_same", "#555555"), ("down", "change_down", "#d62728"))
    for name, attr, colour in series:
        xs, ys = _broken(weeks, [None if getattr(w, attr) is None else 100 * getattr(w, attr) for w in weeks])
        shares.plot(xs, ys, color=colour, marker="o", ms=3, lw=1.2, label=name, zorder=2)
    shares.set_title("(f) consecutive actions whose engagement level went up, stayed, went down", fontsize=10, loc="left")
    shares.set_ylabel("share (%)")
    shares.grid(axis="y", alpha=0.3)
    shares.legend(loc="upper left", fontsize=8, ncol=3)
    axes[-1].set_xlabel("week")
    fig.suptitle("The museum tours week by week")
    fig.tight_layout(rect=(0, 0, 1, 0.98))
    if learning:
        fig.legend(handles=[Patch(color=LEARNING_SHADE, label="learning phase")], loc="upper right", fontsize=8)
    return _save(fig, path, layout=False)


def _stop_level_axes(ax: Axes, cells: Mapping[tuple[int, str], Share], stops: Sequence[int], title: str, ylabel: str) -> None:
    """Grouped bars: one group per stop, one bar per engagement level (share in %)."""
    width = 0.26
    for j, level in enumerate(LEVELS):
        xs, ys, ns = [], [], []
        for stop in stops:
            cell = cells.get((stop, level))
            if cell is None or cell.share is None:
                continue
            xs.append(stop + (j - 1) * width)
            ys.append(100 * cell.share)
            ns.append(cell.n)
        ax.bar(xs, ys, width=width, color=LEVEL_COLOURS[level], label=level, zorder=2)
        for x, y, n in zip(xs, ys, ns):
            ax.text(x, y + 1, str(n), ha="center", va="bottom", fontsize=6, color="#444444")
    if not cells:
        ax.text(0.5, 0.5, "no tours", ha="center", va="center", transform=ax.transAxes, color="grey")
    ax.set_xticks(list(stops))
    ax.set_ylim(0, 122)
    ax.set_yticks(range(0, 101, 20))
    ax.set_xlabel("stop")
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(axis="y", alpha=0.3)
    ax.legend(title="engagement level at the stop", fontsize=7, title_fontsize=7, loc="upper center", ncol=3)


def _side_by_side(
    shares: Mapping[str, Mapping[tuple[int, str], Share]], stops: Sequence[int], ylabel: str, suptitle: str, path: Path
) -> Path:
    fig = _figure(11, 4.2)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, (tag, name) in zip(axes, (("(a)", "static"), ("(b)", "learned"))):
        _stop_level_axes(ax, shares.get(name, {}), stops, f"{tag} {name} tours", ylabel)
    fig.suptitle(suptitle)
    fig.text(0.99, 0.01, "numbers above the bars: how many stops", ha="right", va="bottom", fontsize=7, color="#444444")
    return _save(fig, path)


def _exploration_figure(weeks: Sequence[WeekStats], admissible: int | None, path: Path) -> Path:
    from matplotlib.patches import Patch

    fig = _figure(9, 6)
    top, bottom = fig.subplots(2, 1, sharex=True)
    learning = _runs(weeks, "learning")
    for ax in (top, bottom):
        for first, last in learning:
            ax.axvspan(first - 0.5, last + 0.5, color=LEARNING_SHADE, lw=0, zorder=0)
        ax.grid(axis="y", alpha=0.3)
    top.bar([w.week for w in weeks], [w.new_pairs for w in weeks], color="#555555", width=0.8, zorder=2)
    top.set_title("(a) newly explored state-action pairs", fontsize=10, loc="left")
    top.set_ylabel("new pairs")
    xs, ys = _broken(weeks, [float(w.cumulative_pairs) for w in weeks])
    bottom.plot(xs, ys, color="black", marker="o", ms=3, lw=1.2, zorder=2)
    bottom.set_title("(b) cumulative exploration", fontsize=10, loc="left")
    bottom.set_ylabel("explored pairs")
    bottom.set_xlabel("week")
    if admissible:
        right = bottom.twinx()
        low, high = bottom.get_ylim()
        right.set_ylim(100 * low / admissible, 100 * high / admissible)
        right.set_ylabel(f"% of {admissible} admissible")
    fig.suptitle("Exploration of the state-action space")
    fig.tight_layout(rect=(0, 0, 1, 0.97))
    if learning:
        fig.legend(handles=[Patch(color=LEARNING_SHADE, label="learning phase")], loc="upper right", fontsize=8)
    return _save(fig, path, layout=False)


def write_figures(
    store: EpisodeStore | Tours,
    out_dir: str | Path,
    admissible_pairs: int | None = None,
    marks: Sequence[tuple[float, str]] = (),
    learning_phases: Collection[str] = ("learning",),
) -> list[Path]:
    """Write the study's figures as PNGs into `out_dir`; returns their paths.

    weekly.png (tours, exhibits, completion, engagement, change of engagement per week, the
    weeks of `learning_phases` shaded, a dashed line at each (week, label) of `marks`: where the
    visitors changed), describe_more.png and continuation.png (per stop and level,
    static and learned side by side), exploration.png (new and cumulative explored pairs).
    ReportError when the store holds no finished tour.
    """
    data = store if isinstance(store, Tours) else load_tours(store)
    if not data.tours:
        raise ReportError(
            f"no finished tours in the store ({data.aborted} aborted, {data.running} running): nothing to plot"
        )
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ReportError(f"{out}: cannot create the figures folder: {exc.strerror or exc}") from None
    weeks = weekly_series(data)
    max_stop = max((s.stop for t in data for s in t.stops), default=1)
    more_stops = list(range(1, max(max_stop, 1) + 1))
    cont_stops = list(range(0, max_stop + 1))
    written = [
        _weekly_figure(weeks, out / "weekly.png", marks, learning_phases),
        _side_by_side(
            describe_more_share(data),
            more_stops,
            "describeMoreExhibit given (%)",
            "Extra information per stop and engagement level",
            out / "describe_more.png",
        ),
        _side_by_side(
            continuation_share(data),
            cont_stops,
            "tours continued (%)",
            "Tours continued after each stop, by engagement level (stop 0: describeTour)",
            out / "continuation.png",
        ),
        _exploration_figure(weeks, admissible_pairs, out / "exploration.png"),
    ]
    return written
