"""The simulated deployment of the paper: static, learning with UCBVI, evaluation, verification.

`run_study(StudyConfig(...))` simulates every tour with the full executor (see `sim.py`),
writes all episodes to one SQLite store, and summarises each phase like the paper's
evaluation: tours, exhibits described, completion (ended after every exhibit), the share that
ended at all, engagement, each phase's change relative to static, and how much of the
admissible state-action space was explored.

- static: the plans' default policy (the museum's fixed tour), as the paper's first 103 days;
- learning: UCBVI whose counts are warm-started from the static episodes in the store;
- evaluation: the learned policy without exploration (greedy on the learned values, learning
  off): the policy a museum would keep;
- verification: the static policy again.
"""

from __future__ import annotations

import json
import math
import random
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

from pnpy.museum.schedule import SchedulePhase, default_schedule
from pnpy.settings import DEFAULT_SIGMA, PAPER_LEARNER, LearnerConfig

if TYPE_CHECKING:  # imported where used, so that importing the study stays light
    from pnpy.learning.session import LearningSession
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.sim import TourResult
    from pnpy.runtime.monitors.engagement import EngagementMonitor


class StudyWatch(Protocol):
    """What watches a study as it runs (the live viewer, `pnpy.viewer.study.StudyWatch`): its life
    and, as `pnpy.museum.sim.TourWatch`, its tours."""

    def study_started(self, session: LearningSession, tours: int, admissible: int | None) -> None:
        """The study begins: its learning session, how many tours it runs, the admissible pairs."""
        ...

    def phase_started(self, name: str, policy: str) -> None:
        """A phase begins, with the policy in force."""
        ...

    def study_ended(self) -> None:
        """Every tour ran (the figures and the reference come next)."""
        ...

    def tour_sinks(self, monitor: EngagementMonitor) -> list[Any]:
        """Sinks to add to a tour's run (`pnpy.museum.sim.TourWatch`)."""
        ...

    def tour_ended(self, result: TourResult, meta: dict[str, Any]) -> None:
        """A tour is over (`pnpy.museum.sim.TourWatch`)."""
        ...

TOURS_PER_WEEK = 2300 / (103 / 7)
"""The museum's rate in the static deployment: 2,300 tours in 103 days."""

TOURS = ("death", "tools", "religion", "art")


@dataclass
class StudyConfig:
    out: Path
    static: int = 2300
    learning: int = round(8 * TOURS_PER_WEEK)
    verification: int = round(2 * TOURS_PER_WEEK)
    evaluation: int = 1000
    """Tours with the learned policy, learning off: 1,000 keep the row within about ±3% (400: ±4-5%)."""
    seed: int = 0
    visitor_model: str = "pnpy.museum.visitor:DefaultVisitorModel"
    plans: list[str] = field(default_factory=lambda: [str(default_plan())])
    exhibits: str | None = None
    sigma: float = DEFAULT_SIGMA
    optimistic: bool = True
    paper: bool = False
    """The paper's learner configuration (`PAPER_LEARNER`) instead of pnpy's defaults."""
    learned_policy: str = "ucbvi"
    evaluation_policy: str = "greedy"
    """The evaluation phase's policy (the learned values, no bonus)."""
    figures: bool = True
    progress: bool = True
    reference: bool = True
    """Also search (or read from the cache) the best fixed policy for the visitor model and map."""
    schedule: list[SchedulePhase] | None = None
    """The phases in order (pnpy.museum.schedule); None: static, learning, evaluation and
    verification with the lengths above."""
    memory: float = math.inf
    """The learner's counts halve every this many tours (`LearnerConfig.memory`; inf: never)."""

    def phases(self) -> list[SchedulePhase]:
        """The schedule this study runs."""
        if self.schedule is not None:
            return list(self.schedule)
        return default_schedule(self.static, self.learning, self.evaluation, self.verification)


def learner_of(cfg: StudyConfig) -> LearnerConfig:
    """The learner a study runs: pnpy's defaults or the paper's, with the study's sigma and optimism."""
    from dataclasses import replace

    if cfg.paper:
        return replace(PAPER_LEARNER, sigma=cfg.sigma, memory=cfg.memory)
    return replace(LearnerConfig(), sigma=cfg.sigma, optimistic=cfg.optimistic, memory=cfg.memory)


def default_plan() -> Path:
    return Path(__file__).resolve().parents[2] / "plans" / "museum" / "tour.yaml"


@dataclass
class StudyResult:
    summary: dict[str, Any]
    table: str
    figures: list[Path]
    store: Path
    seconds: float


def run_study(cfg: StudyConfig, echo: Callable[[str], None] = print, watch: StudyWatch | None = None) -> StudyResult:
    """Run the schedule's phases and write the store, summary.json and the figures into cfg.out
    (``watch``: told of the study, its phases and every tour as they run; `pnpy study --view`)."""
    from pnpy.learning.mdp import load_deployment
    from pnpy.learning.session import LearningSession
    from pnpy.learning.store import EpisodeStore
    from pnpy.museum.drift import ChangingVisitorModel
    from pnpy.museum.exhibits import load_exhibits
    from pnpy.museum.sim import TourSimulator
    from pnpy.museum.visitor import visitor_model_for_map

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    db = out / "episodes.db"
    for stale in (db, db.with_name(db.name + "-wal"), db.with_name(db.name + "-shm")):
        stale.unlink(missing_ok=True)
    learner = learner_of(cfg)
    deployment = load_deployment(cfg.plans, **learner.deployment_options())
    exhibits = load_exhibits(cfg.exhibits)
    model = visitor_model_for_map(cfg.visitor_model, cfg.exhibits)
    rng = random.Random(cfg.seed)
    started = time.perf_counter()
    with EpisodeStore(db, power_safe=False) as store:
        store.set_setting("sigma", learner.sigma)
        store.set_setting("horizon", deployment.horizon)
        store.set_setting("optimistic_init", learner.optimistic)
        store.set_setting("learner", "paper" if cfg.paper else "pnpy")
        store.set_setting("seed", cfg.seed)
        session = LearningSession(deployment, policy="static", seed=cfg.seed, store=store, learner=learner)
        session.learn = False
        sim = TourSimulator(session, exhibits, model, seed=cfg.seed, store=store)
        phases = cfg.phases()
        bar = _progress(sum(p.tours for p in phases), cfg.progress)
        if watch is not None:
            sim.watch = watch
            watch.study_started(session, sum(p.tours for p in phases), deployment.admissible_pairs())
        models = {cfg.visitor_model: model}
        marks: list[tuple[float, str]] = []
        learned = False
        week0 = 0
        for number, phase in enumerate(phases):
            if phase.tours <= 0:
                continue
            spec = phase.visitor_model or cfg.visitor_model
            if spec not in models:
                models[spec] = visitor_model_for_map(spec, cfg.exhibits)
            if models[spec] is not sim.model and number:
                marks.append((week0 - 0.5, f"visitors: {spec.rsplit(':', 1)[-1]}"))
            sim.model = models[spec]
            if isinstance(sim.model, ChangingVisitorModel):
                marks.extend(m for m in sim.model.marks() if m not in marks)
            if phase.kind == "learning":
                if not learned:
                    _warm_start(session, store, learner, cfg, deployment.horizon, echo)
                    learned = True
                session.learn = True
                session.policy_name = cfg.learned_policy
            elif phase.kind == "evaluation":
                if not learned:  # evaluate what the static tours alone taught
                    session.warm_start_from_store(store)
                    learned = True
                session.learn = False
                session.policy_name = cfg.evaluation_policy
            else:
                session.learn = False
                session.policy_name = "static"
            if watch is not None:
                watch.phase_started(phase.name, session.policy_name)
            for i in range(phase.tours):
                week = week0 + int(i // TOURS_PER_WEEK)
                t0 = week * 7 * 86400.0 + (i % TOURS_PER_WEEK) * (5 * 6 * 3600.0 / TOURS_PER_WEEK)
                plan = rng.choice([p for p in TOURS if p in deployment.plans] or deployment.plan_names)
                n_ex = exhibits.tours[plan].n_exhibits
                sim.run_tour(plan, t0, meta={"phase": phase.name, "week": week, "exhibits": n_ex})
                bar.update(phase.name)
            week0 += int((phase.tours - 1) // TOURS_PER_WEEK) + 1
        bar.close()
        if watch is not None:
            watch.study_ended()
        admissible = deployment.admissible_pairs()
        summary, table = summarise(store, admissible, session.agent.n_visited_pairs)
        figures: list[Path] = []
        if cfg.figures:
            from pnpy.report.figures import write_figures

            figures = write_figures(
                store,
                out,
                admissible,
                marks=[m for m in marks if m[0] < week0],
                learning_phases={p.name for p in phases if p.kind == "learning"},
            )
    if cfg.reference:
        from pnpy.museum.reference import reference_for

        ref = reference_for(cfg.visitor_model, cfg.exhibits, progress=cfg.progress)
        summary["reference"] = reference_summary(ref)
        table += "\n\n" + format_reference(ref, summary["phases"].get("static"))
    seconds = time.perf_counter() - started
    total = sum(p.tours for p in phases)
    summary["schedule"] = [asdict(p) for p in phases]
    summary["config"] = {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(cfg).items() if k not in ("progress",)}
    summary["seconds"] = round(seconds, 1)
    summary["tours_per_second"] = round(total / seconds, 1) if seconds else None
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return StudyResult(summary, table, figures, db, seconds)


def _warm_start(
    session: LearningSession, store: EpisodeStore, learner: LearnerConfig, cfg: StudyConfig, horizon: int,
    echo: Callable[[str], None],
) -> None:
    """The first learning phase: UCBVI's counts from every step already in the store."""
    warm = session.warm_start_from_store(store)
    which = "the paper's learner" if cfg.paper else "pnpy's learner"
    echo(
        f"learning: UCBVI ({which}) warm-started from {warm} static steps"
        f" (sigma={learner.sigma}, H={horizon}"
        + (", bonus over the options' bounds" if learner.bonus_range == "bound" and learner.net_bounds else "")
        + (f", sharing {learner.share:g} up to {learner.share_cap:g} steps a pair" if learner.share else "")
        + (f", counts halving every {learner.memory:g} tours" if math.isfinite(learner.memory) else "")
        + ")"
    )
    if session.migration is not None and session.migration.changed:
        echo(f"learning: the plans changed since the store was written: {session.migration.describe()}")


def summarise(store: EpisodeStore, admissible: int | None, agent_pairs: int | None = None) -> tuple[dict[str, Any], str]:
    """summary.json's content and the printed table, from the store (`admissible`: the deployment's
    admissible state-action pairs, None when unknown)."""
    from pnpy.report.figures import format_table
    from pnpy.report.metrics import exploration, load_tours, phase_table, relative_change

    tours = load_tours(store)
    table = phase_table(tours)
    explored = exploration(tours, admissible)
    summary: dict[str, Any] = {
        "phases": {
            name: {
                "tours": st.tours,
                "exhibits_mean": st.exhibits_mean,
                "completion_rate": st.completion_rate,
                "ended_rate": st.ended_rate,
                "engagement_mean": st.engagement_mean,
            }
            for name, st in table.items()
        },
        "exploration": {"visited_pairs": explored.visited, "admissible_pairs": explored.admissible, "share": explored.share},
    }
    for phase in table:
        if phase != "static" and "static" in table:
            summary[f"{phase}_vs_static_percent"] = relative_change(table, phase, "static")
    return summary, format_table(table, explored)


def reference_summary(ref: Any) -> dict[str, Any]:
    """summary.json's `reference`: the best fixed policy (pooled over tours) with its intervals."""
    p = ref.pooled
    return {
        "policy": {name: t.best.label() for name, t in ref.tours.items()},
        "tours": p.tours,
        "exhibits_mean": p.exhibits_mean,
        "exhibits_ci": list(p.exhibits_ci),
        "completion_rate": p.completion_rate,
        "completion_ci": list(p.completion_ci),
        "ended_rate": p.ended_rate,
        "engagement_mean": p.engagement_mean,
        "source": "the fast stand-in (pnpy museum best-fixed), confirmation visitors",
    }


def format_reference(ref: Any, static: dict[str, Any] | None) -> str:
    """The reference row printed under the study's table."""
    p = ref.pooled
    lines = [
        f"{'best fixed':<14}{p.tours:>7}{p.exhibits_mean:>10.2f}{100 * p.completion_rate:>10.1f}%{100 * p.ended_rate:>7.1f}%"
        f"{p.engagement_mean:>12.3f}   (stand-in; exhibits 95% CI {p.exhibits_ci[0]:.2f}-{p.exhibits_ci[1]:.2f})",
        "  per tour: " + "; ".join(f"{name} {t.best.label()}" for name, t in ref.tours.items()),
    ]
    if static and static.get("exhibits_mean"):
        gain = 100.0 * (p.exhibits_mean / static["exhibits_mean"] - 1.0)
        lines.append(f"  exhibits against this study's static phase: {gain:+.1f}%")
    return "\n".join(lines)


class _progress:
    """A tqdm bar on stderr (a plain counter line when tqdm is missing or output is not a tty)."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.n = 0
        self.bar = None
        self.enabled = enabled
        self._last = 0.0
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="tour", file=sys.stderr, dynamic_ncols=True)
            except ImportError:
                self.bar = None

    def update(self, phase: str) -> None:
        self.n += 1
        if self.bar is not None:
            self.bar.set_description(phase, refresh=False)
            self.bar.update(1)
        elif self.enabled and (time.monotonic() - self._last > 2 or self.n == self.total):
            self._last = time.monotonic()
            print(f"\r{phase}: {self.n}/{self.total} tours", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)
