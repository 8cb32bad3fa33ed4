"""How fast the learner recovers when the visitors change: the numbers behind docs/museum.md's
"Visitors who change" table and docs/figures/drift.png.

Per drift model, seed and learner memory (`LearnerConfig.memory`, inf: the stationary UCBVI),
one study through `pnpy.museum.study.run_study` with a schedule: the static phase (2,300 tours,
weeks 0-14, before any change) and one long learning phase through the change and `--after`
tours beyond it (the step change at week 19; the slow drift from week 15 to week 41, counted
from its end). The target is 90% of the exhibits of the best fixed policy for the visitors after
the change (`ChangedVisitorModel`, found by `pnpy museum best-fixed`'s search, cached).

Printed per model and memory: tours after the change until the mean of the last `--window`
tours is back at the target (mean ± spread over seeds; "not within N" when it never is), and
the exhibits per tour over the last `--window` tours.

    python benchmarks/drift_recovery.py --seeds 0 1 2 --memories inf 1000 --figure docs/figures/drift.png
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MODELS = {
    "step": ("pnpy.museum.drift:StepChangeVisitorModel", "the liked exhibits change places at week 19"),
    "slow": ("pnpy.museum.drift:SlowDriftVisitorModel", "appeals move from week 15 to week 41"),
    "audience": ("pnpy.museum.visitor:DefaultVisitorModel", "at week 19 the default visitors give way to the themes model's"),
}
AFTER_MODEL = {
    "step": "pnpy.museum.drift:ChangedVisitorModel",
    "slow": "pnpy.museum.drift:ChangedVisitorModel",
    "audience": str(ROOT / "tests/fixtures/visitors/themes.py") + ":ThemeVisitorModel",
}
AUDIENCE_WEEK = 19.0


def change_week(name: str) -> float:
    """The week from which recovery is counted: the step, or the end of the drift."""
    from pnpy.museum.drift import SlowDriftVisitorModel, StepChangeVisitorModel

    if name == "step":
        return StepChangeVisitorModel().change_week
    if name == "audience":
        return AUDIENCE_WEEK
    m = SlowDriftVisitorModel()
    return m.start_week + m.drift_weeks


def run_one(job: tuple[str, float, int, int, int]) -> dict:
    """One study: static, then learning through the change; per learning tour its week and exhibits."""
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.schedule import SchedulePhase
    from pnpy.museum.study import TOURS_PER_WEEK, StudyConfig, run_study
    from pnpy.report.metrics import load_tours

    name, memory, seed, static, after = job
    first_learning_week = math.ceil(static / TOURS_PER_WEEK)
    before = round((change_week(name) - first_learning_week) * TOURS_PER_WEEK)
    schedule = [SchedulePhase("static", static), SchedulePhase("learning", before + after)]
    if name == "audience":  # a phase of its own with the new visitors, from the change week on
        schedule[1:] = [SchedulePhase("learning", before), SchedulePhase("learning", after, visitor_model=AFTER_MODEL[name])]
    with tempfile.TemporaryDirectory() as tmp:
        cfg = StudyConfig(
            out=Path(tmp),
            seed=seed,
            visitor_model=MODELS[name][0],
            schedule=schedule,
            memory=memory,
            figures=False,
            reference=False,
            progress=False,
        )
        run_study(cfg, echo=lambda _: None)
        with EpisodeStore(Path(tmp) / "episodes.db", read_only=True) as store:
            tours = load_tours(store)
    return {
        "model": name,
        "memory": memory,
        "seed": seed,
        "weeks": [t.week for t in tours],
        "exhibits": [t.exhibits_visited for t in tours],
        "phases": [t.phase for t in tours],
    }


def after_change(run: dict) -> list[int]:
    """Exhibits of each learning tour from the change (the end of the drift) on."""
    start = change_week(run["model"])
    return [e for w, e, p in zip(run["weeks"], run["exhibits"], run["phases"]) if p == "learning" and w >= start]


def recovery(run: dict, target: float, window: int) -> int | None:
    """Tours after the change until the trailing `window`-tour mean is at `target` (None: never)."""
    after = after_change(run)
    total = sum(after[:window])
    for n in range(window, len(after) + 1):
        if n > window:
            total += after[n - 1] - after[n - 1 - window]
        if total / window >= target:
            return n
    return None


def first_window(run: dict, window: int) -> float:
    """Exhibits per tour over the first `window` tours after the change (its end, for the drift)."""
    return statistics.mean(after_change(run)[:window])


def weekly(run: dict) -> dict[int, float]:
    sums: dict[int, list[int]] = {}
    for w, e in zip(run["weeks"], run["exhibits"]):
        sums.setdefault(w, []).append(e)
    return {w: sum(v) / len(v) for w, v in sorted(sums.items())}


def _spread(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:.0f}"
    return f"{statistics.mean(values):.0f} ± {statistics.pstdev(values):.0f}"


def figure(runs: list[dict], all_refs: dict[str, dict[str, float]], static_weeks: int, path: Path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from pnpy.museum.drift import SlowDriftVisitorModel, StepChangeVisitorModel

    models = sorted({r["model"] for r in runs}, key=list(MODELS).index)
    fig = Figure(figsize=(9, 3.6 * len(models)), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(len(models), 1, squeeze=False)[:, 0]
    colours = ["#222222", "#1f77b4", "#d62728", "#2ca02c"]
    for tag, ax, name in zip("abc", axes, models):
        refs = all_refs[name]
        mine = [r for r in runs if r["model"] == name]
        last = max(w for r in mine for w in r["weeks"])
        ax.axvspan(static_weeks - 0.5, last + 0.5, color="#cfe2f3", lw=0, zorder=0)
        for i, memory in enumerate(sorted({r["memory"] for r in mine})):
            series = [weekly(r) for r in mine if r["memory"] == memory]
            weeks = sorted(set().union(*series))
            ys = [statistics.mean(s[w] for s in series if w in s) for w in weeks]
            label = "stationary UCBVI" if math.isinf(memory) else f"counts halve every {memory:g} tours"
            ax.plot(weeks, ys, marker="o", ms=2.5, lw=1.2, color=colours[i % len(colours)], label=label, zorder=2)
        ax.axhline(refs["before"], color="grey", lw=1, ls=":", label="best fixed, visitors before")
        ax.axhline(refs["after"], color="#b35806", lw=1, ls=":", label="best fixed, visitors after")
        ax.axhline(0.9 * refs["after"], color="#b35806", lw=0.8, ls="-.", label="90% of it (the target)")
        if name == "slow":
            m = SlowDriftVisitorModel()
            ax.axvline(m.start_week, color="#b35806", lw=1.2, ls="--")
            ax.axvline(m.start_week + m.drift_weeks, color="#b35806", lw=1.2, ls="--")
        else:
            week = StepChangeVisitorModel().change_week if name == "step" else AUDIENCE_WEEK
            ax.axvline(week, color="#b35806", lw=1.2, ls="--")
        ax.set_title(f"({tag}) {name}: {MODELS[name][1]}", fontsize=10, loc="left")
        ax.set_ylabel("exhibits per tour")
        ax.set_xlabel("week (learning shaded)")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=7, loc="lower left", ncol=2)
    fig.suptitle(f"Exhibits per tour week by week, mean of {len({r['seed'] for r in runs})} seeds")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=list(MODELS))
    ap.add_argument("--memories", nargs="+", type=float, default=[math.inf, 1000.0],
                    help="LearnerConfig.memory values, in tours (inf: the stationary learner)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    ap.add_argument("--static", type=int, default=2300)
    ap.add_argument("--after", type=int, default=1500, help="learning tours after the change (its end, for the drift)")
    ap.add_argument("--window", type=int, default=156, help="tours in the trailing mean (about a week)")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--json", type=Path, help="write every number here")
    ap.add_argument("--figure", type=Path, help="write the weekly figure here (e.g. docs/figures/drift.png)")
    args = ap.parse_args()

    from pnpy.museum.reference import reference_for
    from pnpy.museum.study import TOURS_PER_WEEK

    print("best fixed policies (the stand-in's search, cached) ...", file=sys.stderr)
    before = reference_for(workers=args.jobs).pooled.exhibits_mean
    refs = {
        name: {"before": before, "after": reference_for(AFTER_MODEL[name], workers=args.jobs).pooled.exhibits_mean}
        for name in args.models
    }
    jobs = [(m, mem, s, args.static, args.after) for m in args.models for mem in args.memories for s in args.seeds]
    print(f"{len(jobs)} studies on {args.jobs} processes ...", file=sys.stderr)
    with ProcessPoolExecutor(args.jobs) as pool:
        runs = list(pool.map(run_one, jobs))
    print(f"trailing mean of {args.window} tours; target: 90% of the best fixed policy's exhibits for the visitors after")
    for name in args.models:
        print(f"  {name}: best fixed {refs[name]['before']:.2f} before the change, {refs[name]['after']:.2f} after"
              f" (target {0.9 * refs[name]['after']:.2f})")
    print()
    print(f"{'model':<10}{'learner':<24}{'tours to recover':>20}{'exhibits, first window':>24}{'last window':>16}")
    rows = []
    for name in args.models:
        for memory in args.memories:
            mine = [r for r in runs if r["model"] == name and r["memory"] == memory]
            rec = [recovery(r, 0.9 * refs[name]["after"], args.window) for r in mine]
            tail = [statistics.mean(r["exhibits"][-args.window:]) for r in mine]
            head = [first_window(r, args.window) for r in mine]
            got = [x for x in rec if x is not None]
            shown = _spread([float(x) for x in got]) if got else ""
            if len(got) < len(rec):
                shown = f"{len(rec) - len(got)}/{len(rec)} not within {args.after}" + (f"; {shown}" if shown else "")
            label = "stationary" if math.isinf(memory) else f"memory {memory:g} tours"
            print(f"{name:<10}{label:<24}{shown:>20}{statistics.mean(head):>16.2f} ± {statistics.pstdev(head):.2f}"
                  f"{statistics.mean(tail):>9.2f} ± {statistics.pstdev(tail):.2f}")
            rows.append({"model": name, "memory": memory, "recovery": rec, "first_exhibits": head, "tail_exhibits": tail})
    if args.json:
        args.json.write_text(json.dumps({"references": refs, "rows": rows,
                                         "runs": runs}, default=str) + "\n")
    if args.figure:
        figure(runs, refs, math.ceil(args.static / TOURS_PER_WEEK), args.figure)
        print(f"\nwrote {args.figure}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
