"""What the learner gives, not how fast: learning curves against static and the best fixed policy.

For each visitor model (the default and five test-fixture models, written before anything
was tuned) and seed, two studies run through the full executor: pnpy's learner and the paper's
(`--paper`). Printed per model: exhibits described and completion (ended after every exhibit)
of the static phase, the learning phase, the evaluation phase (the learned policy without
exploration) and the best fixed policy (the reference search in the stand-in), with the change
against static; the mean and spread over seeds. The figure plots, per 100 tours, exhibits and
completion of the learning phase for both learners, with static, evaluation and best fixed as
lines.

    python benchmarks/bench_learning.py                 # 3 seeds, 4 models: long (about an hour)
    python benchmarks/bench_learning.py --quick         # seed 0, default model, 600 + 600 tours
    python benchmarks/bench_learning.py --figure docs/figures/learning.png
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

FIXTURES = ROOT / "tests" / "fixtures" / "visitors"
MODELS: dict[str, tuple[str, str | None]] = {
    "default": ("pnpy.museum.visitor:DefaultVisitorModel", None),
    "groups": (str(FIXTURES / "groups.py") + ":GroupVisitorModel", None),
    "themes": (str(FIXTURES / "themes.py") + ":ThemeVisitorModel", None),
    "gallery": (str(FIXTURES / "gallery.py") + ":GalleryVisitorModel", str(FIXTURES / "gallery_b.data.yaml")),
    "budget": (str(FIXTURES / "budget.py") + ":BudgetVisitorModel", None),
    "narrative": (str(FIXTURES / "narrative.py") + ":NarrativeVisitorModel", None),
}
BLOCK = 100


@dataclass
class Run:
    """One study: per-phase means and the learning phase's curve per block of tours."""

    phases: dict[str, dict[str, float]]
    curve: list[tuple[float, float]] = field(default_factory=list)


def study(model: str, exhibits: str | None, seed: int, paper: bool, sizes: tuple[int, int, int]) -> Run:
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.study import StudyConfig, run_study
    from pnpy.report.metrics import load_tours

    static, learning, evaluation = sizes
    with tempfile.TemporaryDirectory() as tmp:
        cfg = StudyConfig(
            out=Path(tmp), static=static, learning=learning, evaluation=evaluation, verification=0, seed=seed,
            visitor_model=model, exhibits=exhibits, paper=paper, figures=False, progress=False, reference=False,
        )
        result = run_study(cfg, echo=lambda _msg: None)
        with EpisodeStore(result.store, read_only=True) as store:
            learned = [t for t in load_tours(store) if t.phase == "learning"]
    curve = []
    for i in range(0, len(learned) - BLOCK + 1, BLOCK):
        block = learned[i : i + BLOCK]
        curve.append((sum(t.exhibits_visited for t in block) / BLOCK, sum(t.completed for t in block) / BLOCK))
    phases = {
        name: {"exhibits": p["exhibits_mean"], "completion": p["completion_rate"]}
        for name, p in result.summary["phases"].items()
    }
    return Run(phases, curve)


def pct(a: float, b: float) -> float:
    return 100.0 * (a / b - 1.0) if b else float("nan")


def spread(values: list[float]) -> str:
    if len(values) == 1:
        return f"{values[0]:+6.1f}%"
    return f"{statistics.mean(values):+6.1f}% ±{statistics.pstdev(values):4.1f}"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="seed 0, the default model, 600 + 600 + 200 tours")
    ap.add_argument("--models", nargs="+", choices=list(MODELS), help="visitor models (default: all, or default with --quick)")
    ap.add_argument("--seeds", type=int, nargs="+", help="seeds (default 0 1 2, or 0 with --quick)")
    ap.add_argument("--figure", help="write the learning curves here (PNG)")
    ap.add_argument("--json", help="write every number here")
    ap.add_argument("--jobs", type=int, default=os.cpu_count() or 1, help="studies run at once (default: the CPUs)")
    args = ap.parse_args()
    from pnpy.museum.reference import reference_for

    models = args.models or (["default"] if args.quick else list(MODELS))
    seeds = args.seeds or ([0] if args.quick else [0, 1, 2])
    sizes = (600, 600, 200) if args.quick else (2300, 1250, 1000)
    out: dict[str, dict] = {}
    print(f"{'model':<10}{'learner':<7}{'phase':<12}{'exhibits':>10}{'vs static':>16}{'completed':>11}{'vs static':>16}")
    jobs = [(name, learner, s) for name in models for learner in ("pnpy", "paper") for s in seeds]
    with ProcessPoolExecutor(args.jobs) as pool:
        futures = {
            job: pool.submit(study, MODELS[job[0]][0], MODELS[job[0]][1], job[2], job[1] == "paper", sizes) for job in jobs
        }
        done = {job: f.result() for job, f in futures.items()}
    for name in models:
        spec, exhibits = MODELS[name]
        ref = reference_for(spec, exhibits)
        runs = {learner: [done[(name, learner, s)] for s in seeds] for learner in ("pnpy", "paper")}
        out[name] = {"reference": {"exhibits": ref.pooled.exhibits_mean, "completion": ref.pooled.completion_rate}, "runs": {}}
        for learner, rs in runs.items():
            out[name]["runs"][learner] = [{"phases": r.phases, "curve": r.curve} for r in rs]
            for phase in ("static", "learning", "evaluation"):
                ex = [r.phases[phase]["exhibits"] for r in rs]
                co = [r.phases[phase]["completion"] for r in rs]
                dex = [pct(r.phases[phase]["exhibits"], r.phases["static"]["exhibits"]) for r in rs]
                dco = [pct(r.phases[phase]["completion"], r.phases["static"]["completion"]) for r in rs]
                print(f"{name:<10}{learner:<7}{phase:<12}{statistics.mean(ex):>10.2f}{spread(dex):>16}"
                      f"{100 * statistics.mean(co):>10.1f}%{spread(dco):>16}")
        static_ex = statistics.mean(r.phases["static"]["exhibits"] for r in runs["pnpy"])
        static_co = statistics.mean(r.phases["static"]["completion"] for r in runs["pnpy"])
        print(f"{name:<10}{'fixed':<7}{'best fixed':<12}{ref.pooled.exhibits_mean:>10.2f}"
              f"{pct(ref.pooled.exhibits_mean, static_ex):>+15.1f}%"
              f"{100 * ref.pooled.completion_rate:>10.1f}%{pct(ref.pooled.completion_rate, static_co):>+15.1f}%")
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
    if args.figure:
        plot(out, Path(args.figure))
        print(f"wrote {args.figure}")
    return 0


def plot(out: dict[str, dict], path: Path) -> None:
    """Exhibits (top) and completion (below it) per 100 learning tours, one panel pair per model,
    three models a row."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    ncols = min(3, len(out))
    bands = -(-len(out) // ncols)
    fig = Figure(figsize=(4.2 * ncols, 6.4 * bands), dpi=100)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2 * bands, ncols, squeeze=False)
    for extra in range(len(out), bands * ncols):
        for row in (0, 1):
            axes[2 * (extra // ncols) + row][extra % ncols].set_visible(False)
    for index, (name, data) in enumerate(out.items()):
        band, col = divmod(index, ncols)
        for row, (key, label) in enumerate((("exhibits", "exhibits per tour"), ("completion", "completed (%)"))):
            ax = axes[2 * band + row][col]
            scale = 100.0 if key == "completion" else 1.0
            for learner, color in (("pnpy", "tab:blue"), ("paper", "tab:orange")):
                runs = data["runs"][learner]
                n = min(len(r["curve"]) for r in runs)
                mean = [scale * statistics.mean(r["curve"][i][row] for r in runs) for i in range(n)]
                ax.plot([BLOCK * (i + 1) for i in range(n)], mean, color=color, marker="o", ms=3, label=f"learning: {learner}")
                ev = scale * statistics.mean(r["phases"]["evaluation"][key] for r in runs)
                ax.axhline(ev, color=color, ls=":", label=f"evaluation: {learner}")
            st = scale * statistics.mean(r["phases"]["static"][key] for r in data["runs"]["pnpy"])
            ax.axhline(st, color="black", ls="--", label="static")
            ax.axhline(scale * data["reference"][key], color="tab:green", ls="-.", label="best fixed")
            ax.set_title(f"{name}: {label}", fontsize=9)
            ax.set_xlabel("learning tours", fontsize=8)
            if row == 0 and index == 0:
                ax.legend(fontsize=6)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format="png")


if __name__ == "__main__":
    sys.exit(main())
