"""The best fixed policy per tour, searched in the calibration stand-in: a reference for learners.

A *fixed policy* of a tour is an exhibit order (a permutation of its exhibits) and a
describe-more rule (`pnpy.museum.calibration.MORE_RULES`, each a function of what a learner
sees after a describeExhibit). `best_fixed` races every such candidate with common random
numbers (all candidates of a round see the same visitors): round 1 runs every candidate on
`first_tours` visitors, each round keeps the best `keep` share and adds `growth` times as
many visitors, until a handful remain; the finalists and the static policy (order static,
more asked) are then run on fresh visitors (`confirm_tours`), and the winner is picked on
that confirmation data alone. The objective is the mean number of exhibits described;
finalists within noise of the best (a paired 95% interval on the same visitors) are told
apart by completion.

Candidates of one visitor share their common prefix: the stand-in's `TourRun` is cloned
where two candidates part (another next exhibit, or describe more or not), so 5,040
candidates of a 6-exhibit tour cost a few hundred tours per visitor, not 5,040. Every
result equals `simulate_tour` with the same visitor seed (checked per tour before the search;
a model whose visitors cannot be cloned faithfully is simulated candidate by candidate).

`reference_for(spec, exhibits)` caches the result as JSON under `$PNPY_CACHE_DIR` or
`~/.cache/pnpy/reference/`.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import inspect
import itertools
import json
import math
import multiprocessing
import os
import random
import sys
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from pnpy.museum.calibration import MORE_RULES, SimTour, TourRun, gives_more, simulate_tour
from pnpy.museum.exhibits import ExhibitMap, default_exhibits_path, load_exhibits
from pnpy.museum.visitor import DEFAULT_MODEL, VisitorModel, load_visitor_model, map_params

__all__ = [
    "FORMAT_VERSION",
    "Policy",
    "PolicyStats",
    "Reference",
    "SearchSettings",
    "TourReference",
    "best_fixed",
    "cache_dir",
    "candidates",
    "cache_key",
    "evaluate",
    "reference_for",
    "wilson",
]

FORMAT_VERSION = 1
STATIC_RULE = "asked"
Z95 = 1.959963984540054


# ----------------------------------------------------------------------------- results


@dataclass(frozen=True)
class Policy:
    """A fixed policy of one tour: the exhibit order and the describe-more rule."""

    order: tuple[int, ...]
    rule: str

    def label(self) -> str:
        return f"{'-'.join(map(str, self.order))} / {self.rule}"


@dataclass(frozen=True)
class PolicyStats:
    """What a policy gave on the confirmation visitors, with 95% intervals."""

    tours: int
    exhibits_mean: float
    exhibits_ci: tuple[float, float]
    """Normal interval of the mean exhibits described."""
    completion_rate: float
    completion_ci: tuple[float, float]
    """Wilson interval; completed = ended after describing every exhibit."""
    ended_rate: float
    ended_ci: tuple[float, float]
    engagement_mean: float
    """Mean of the per-action mean engagements, pooled over tours (as `statistics`)."""


@dataclass(frozen=True)
class TourReference:
    """The search of one tour: its winner, the static policy and the finalists beside it."""

    tour: str
    best: Policy
    stats: PolicyStats
    static: PolicyStats
    candidates: int
    rounds: tuple[tuple[int, int], ...]
    """(candidates raced, visitors each so far) per round."""
    finalists: tuple[tuple[Policy, PolicyStats], ...] = ()


@dataclass(frozen=True)
class SearchSettings:
    """How `best_fixed` searches; part of the cache key."""

    seed: int = 0
    first_tours: int = 30
    growth: int = 4
    keep: float = 0.1
    finalists: int = 3
    confirm_tours: int = 3000
    rules: tuple[str, ...] = MORE_RULES


@dataclass(frozen=True)
class Reference:
    """The best fixed policy of every tour, pooled over tours drawn uniformly, against static."""

    model: str
    exhibits: str
    tours: dict[str, TourReference]
    pooled: PolicyStats
    """The per-tour winners, each tour drawn uniformly (as the study draws them)."""
    static: PolicyStats
    """The static policy (order static, more asked) on the same confirmation visitors."""
    settings: SearchSettings
    seconds: float
    """Wall-clock seconds of the search."""
    cpu_seconds: float = 0.0
    """CPU seconds of the search, its worker processes included."""
    key: str = ""
    """The cache key it was stored under (empty when not cached)."""

    def relative_change(self) -> dict[str, float | None]:
        """Pooled winner against static, in percent (+10 means 10% more)."""
        def pct(a: float, b: float) -> float | None:
            return None if not b else 100.0 * (a - b) / b

        p, s = self.pooled, self.static
        return {
            "exhibits": pct(p.exhibits_mean, s.exhibits_mean),
            "completion": pct(p.completion_rate, s.completion_rate),
            "ended": pct(p.ended_rate, s.ended_rate),
            "engagement": pct(p.engagement_mean, s.engagement_mean),
        }

    def to_json(self) -> str:
        return json.dumps(dataclasses.asdict(self), indent=1) + "\n"

    @classmethod
    def from_json(cls, text: str) -> Reference:
        """Read `to_json`'s output (ValueError when it is not a reference of this format)."""
        try:
            d = json.loads(text)
            return cls(
                model=d["model"],
                exhibits=d["exhibits"],
                tours={name: _tour_ref(t) for name, t in d["tours"].items()},
                pooled=_stats(d["pooled"]),
                static=_stats(d["static"]),
                settings=SearchSettings(**{**d["settings"], "rules": tuple(d["settings"]["rules"])}),
                seconds=float(d["seconds"]),
                cpu_seconds=float(d.get("cpu_seconds", 0.0)),
                key=d.get("key", ""),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"not a best-fixed reference: {exc}") from None


def _stats(d: dict[str, Any]) -> PolicyStats:
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}  # read from JSON
    return PolicyStats(**fields)


def _policy(d: dict[str, Any]) -> Policy:
    return Policy(tuple(d["order"]), d["rule"])


def _tour_ref(d: dict[str, Any]) -> TourReference:
    return TourReference(
        tour=d["tour"],
        best=_policy(d["best"]),
        stats=_stats(d["stats"]),
        static=_stats(d["static"]),
        candidates=d["candidates"],
        rounds=tuple(tuple(r) for r in d["rounds"]),
        finalists=tuple((_policy(p), _stats(s)) for p, s in d["finalists"]),
    )


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval of k successes in n trials ((0, 1) when n is 0)."""
    if n <= 0:
        return (0.0, 1.0)
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (max(0.0, centre - half), min(1.0, centre + half))


@dataclass
class _Acc:
    """Running sums of one candidate's tours (mergeable across workers)."""

    n: int = 0
    described: int = 0
    described_sq: int = 0
    completed: int = 0
    ended: int = 0
    engagement_sum: float = 0.0
    engagement_n: int = 0
    per_tour: list[int] | None = None
    """Exhibits described per visitor, in seed order (kept for the confirmation only)."""

    def add(self, r: SimTour) -> None:
        self.n += 1
        self.described += r.described
        self.described_sq += r.described * r.described
        self.completed += r.completed
        self.ended += r.ended
        self.engagement_sum += sum(r.means)
        self.engagement_n += len(r.means)
        if self.per_tour is not None:
            self.per_tour.append(r.described)

    def merge(self, other: _Acc) -> _Acc:
        self.n += other.n
        self.described += other.described
        self.described_sq += other.described_sq
        self.completed += other.completed
        self.ended += other.ended
        self.engagement_sum += other.engagement_sum
        self.engagement_n += other.engagement_n
        if self.per_tour is not None and other.per_tour is not None:
            self.per_tour.extend(other.per_tour)
        return self

    @property
    def mean(self) -> float:
        return self.described / self.n if self.n else float("nan")

    @property
    def completion(self) -> float:
        return self.completed / self.n if self.n else float("nan")

    def stats(self) -> PolicyStats:
        n = self.n
        var = max(0.0, self.described_sq / n - self.mean**2) * n / (n - 1) if n > 1 else 0.0
        half = Z95 * math.sqrt(var / n) if n else float("nan")
        return PolicyStats(
            tours=n,
            exhibits_mean=self.mean,
            exhibits_ci=(self.mean - half, self.mean + half),
            completion_rate=self.completion,
            completion_ci=wilson(self.completed, n),
            ended_rate=self.ended / n if n else float("nan"),
            ended_ci=wilson(self.ended, n),
            engagement_mean=self.engagement_sum / self.engagement_n if self.engagement_n else float("nan"),
        )


# -------------------------------------------------------------------------- simulation


def _branch(run: TourRun, depth: int, members: list[int], cands: Sequence[Policy], out: list[SimTour | None]) -> None:
    """Play every candidate in `members` on from `run` (their common prefix ends at `depth`)."""
    if run.dropped:
        r = run.result()
        for m in members:
            out[m] = r
        return
    groups: dict[int | None, list[int]] = {}
    for m in members:
        order = cands[m].order
        groups.setdefault(order[depth] if depth < len(order) else None, []).append(m)
    items = list(groups.items())
    for i, (exhibit, group) in enumerate(items):
        here = run if i == len(items) - 1 else run.clone()
        if exhibit is None:
            here.act("endTour")
            r = here.result()
            for m in group:
                out[m] = r
            continue
        if not (here.act(f"gotoExhibit_{exhibit}") and here.act("describeExhibit")):
            _branch(here, depth + 1, group, cands, out)
            continue
        level, asked = here.last_level, here.trace.asked_more
        gives = [gives_more(cands[m].rule, level, asked) for m in group]
        more = [m for m, g in zip(group, gives) if g]
        rest = [m for m, g in zip(group, gives) if not g]
        parts = [p for p in ((True, more), (False, rest)) if p[1]]
        for j, (give, part) in enumerate(parts):
            there = here if j == len(parts) - 1 else here.clone()
            if give:
                there.act("describeMoreExhibit")
            _branch(there, depth + 1, part, cands, out)


def evaluate(
    model: VisitorModel, exhibit_map: ExhibitMap, tour: str, seed: int, cands: Sequence[Policy], branching: bool = True
) -> list[SimTour]:
    """The tour of every candidate with the visitor of `seed` (= `simulate_tour` with Random(seed))."""
    if not branching:
        return [simulate_tour(model, exhibit_map, tour, random.Random(seed), list(c.order), c.rule) for c in cands]
    run = TourRun(model, exhibit_map, tour, random.Random(seed))
    out: list[SimTour | None] = [None] * len(cands)
    run.act("describeTour")
    _branch(run, 0, list(range(len(cands))), cands, out)
    return out  # type: ignore[return-value]


def _can_branch(model: VisitorModel, exhibit_map: ExhibitMap, tour: str, seed: int) -> bool:
    """Whether branched tours equal plain ones for this model (visitors clone faithfully)."""
    ids = [e.id for e in exhibit_map.tour(tour).exhibits]
    cands = [Policy(tuple(ids), r) for r in MORE_RULES] + [Policy(tuple(reversed(ids)), r) for r in ("always", "never")]
    try:
        for s in range(seed, seed + 3):
            if evaluate(model, exhibit_map, tour, s, cands) != evaluate(model, exhibit_map, tour, s, cands, False):
                return False
    except (TypeError, copy.Error, AttributeError):
        return False
    return True


_WORKER: dict[str, object] = {}


def _init_worker(model: VisitorModel, exhibit_map: ExhibitMap) -> None:
    _WORKER.update(model=model, map=exhibit_map)


_Job = tuple[str, list[int], list[Policy], bool, bool]
"""(tour, visitor seeds, candidates, branching, keep_per_tour): one chunk of a `_Batch`."""


def _job(args: _Job) -> list[_Acc]:
    """Worker: accumulate every candidate over a chunk of visitor seeds."""
    tour, seeds, cands, branching, keep_per_tour = args
    model, exhibit_map = _WORKER["model"], _WORKER["map"]
    accs = [_Acc(per_tour=[] if keep_per_tour else None) for _ in cands]
    for s in seeds:
        for acc, r in zip(accs, evaluate(model, exhibit_map, tour, s, cands, branching)):  # type: ignore[arg-type]
            acc.add(r)
    return accs


def _seed(base: int, tour: str, phase: str, i: int) -> int:
    """The visitor seed number i of a tour and phase (same for every candidate: common random numbers)."""
    digest = hashlib.blake2b(f"{base}:{tour}:{phase}:{i}".encode(), digest_size=8).digest()
    return int.from_bytes(digest, "big")


class _Runner:
    """Runs jobs in a fixed order, in worker processes when asked (results do not depend on it)."""

    def __init__(self, model: VisitorModel, exhibit_map: ExhibitMap, workers: int) -> None:
        self.pool = None
        _init_worker(model, exhibit_map)
        if workers > 1 and "fork" in multiprocessing.get_all_start_methods():
            ctx = multiprocessing.get_context("fork")
            self.pool = ctx.Pool(workers, initializer=_init_worker, initargs=(model, exhibit_map))

    def map(self, jobs: list[_Job], on_done: Callable[[int], None]) -> list[list[_Acc]]:
        results = []
        it = self.pool.imap(_job, jobs) if self.pool is not None else map(_job, jobs)
        for job, res in zip(jobs, it):
            results.append(res)
            on_done(len(job[1]) * len(job[2]))
        return results

    def close(self) -> None:
        if self.pool is not None:
            self.pool.close()
            self.pool.join()


@dataclass(frozen=True)
class _Batch:
    """Some candidates of one tour on some visitor seeds."""

    tour: str
    seeds: list[int]
    cands: list[Policy]
    branching: bool
    keep_per_tour: bool = False


def _run(runner: _Runner, batches: Sequence[_Batch], chunk: int, on_done: Callable[[int], None]) -> list[list[_Acc]]:
    """Sums per candidate of every batch; chunks of seeds run in parallel, merged in seed order."""
    jobs, owner = [], []
    for b, batch in enumerate(batches):
        for i in range(0, len(batch.seeds), chunk):
            jobs.append((batch.tour, batch.seeds[i : i + chunk], batch.cands, batch.branching, batch.keep_per_tour))
            owner.append(b)
    totals = [[_Acc(per_tour=[] if b.keep_per_tour else None) for _ in b.cands] for b in batches]
    for b, accs in zip(owner, runner.map(jobs, on_done)):
        for t, a in zip(totals[b], accs):
            t.merge(a)
    return totals


# ------------------------------------------------------------------------------ search


def candidates(exhibit_map: ExhibitMap, tour: str, rules: Sequence[str] = MORE_RULES) -> list[Policy]:
    """Every exhibit order of the tour times every describe-more rule (static first)."""
    ids = [e.id for e in exhibit_map.tour(tour).exhibits]
    return [Policy(tuple(order), rule) for order in itertools.permutations(ids) for rule in rules]


def _schedule(n_cands: int, s: SearchSettings) -> list[tuple[int, int]]:
    """(candidates raced, visitors each so far) per round, until a handful remain."""
    rounds, n, tours = [], n_cands, s.first_tours
    while n > s.finalists:
        rounds.append((n, tours))
        n = max(s.finalists, math.ceil(n * s.keep))
        if n <= 2 * s.finalists:
            break
        tours *= s.growth
    return rounds


def _rank(accs: Sequence[_Acc]) -> list[int]:
    """Candidates best first: mean exhibits described, then completion, then the first listed."""
    return sorted(range(len(accs)), key=lambda i: (-accs[i].mean, -accs[i].completion, i))


def _paired_gap(a: _Acc, b: _Acc) -> tuple[float, float]:
    """Mean of a - b over the same visitors and its 95% half-width."""
    d = [x - y for x, y in zip(a.per_tour or [], b.per_tour or [])]
    n = len(d)
    if n < 2:
        return (a.mean - b.mean, float("inf"))
    m = sum(d) / n
    var = sum((x - m) ** 2 for x in d) / (n - 1)
    return (m, Z95 * math.sqrt(var / n))


def _pick(accs: Sequence[_Acc]) -> int:
    """The winner on confirmation data: most exhibits; near-ties (paired CI) go to completion."""
    best = _rank(accs)[0]

    def tied(i: int) -> bool:
        gap, half = _paired_gap(accs[best], accs[i])
        return i == best or gap <= half

    near = [i for i in range(len(accs)) if tied(i)]
    return max(near, key=lambda i: (accs[i].completion, accs[i].mean, -i))


class _Progress:
    """A tqdm bar on stderr (a plain counter line without tqdm); a no-op when disabled."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.bar, self.enabled, self.n, self.total, self._last, self.text = None, enabled, 0, total, 0.0, ""
        if enabled:
            try:
                from tqdm import tqdm

                self.bar = tqdm(total=total, unit="tour", unit_scale=True, file=sys.stderr, dynamic_ncols=True)
            except ImportError:
                pass

    def describe(self, text: str) -> None:
        if self.bar is not None:
            self.bar.set_description(text)
        self.text = text

    def update(self, n: int) -> None:
        self.n += n
        if self.bar is not None:
            self.bar.update(n)
        elif self.enabled and time.monotonic() - self._last > 2:
            self._last = time.monotonic()
            print(f"\r{self.text}: {self.n}/{self.total} candidate tours", end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            print(file=sys.stderr)


@dataclass
class _Race:
    """The search of one tour in progress."""

    tour: str
    cands: list[Policy]
    static: Policy
    rounds: list[tuple[int, int]]
    branching: bool
    alive: list[int]
    accs: list[_Acc]
    done: int = 0

    def batch(self, r: int, seed: int) -> _Batch:
        """Round r's new visitors for the candidates still in the race."""
        seeds = [_seed(seed, self.tour, "search", i) for i in range(self.done, self.rounds[r][1])]
        return _Batch(self.tour, seeds, [self.cands[i] for i in self.alive], self.branching)

    def cut(self, r: int, sums: list[_Acc], s: SearchSettings) -> None:
        """Add round r's sums and keep the best candidates (the finalists after the last round)."""
        for i, a in zip(self.alive, sums):
            self.accs[i].merge(a)
        self.done = self.rounds[r][1]
        ranked = _rank([self.accs[i] for i in self.alive])
        n_keep = s.finalists if r == len(self.rounds) - 1 else max(s.finalists, math.ceil(len(self.alive) * s.keep))
        self.alive = [self.alive[j] for j in ranked[:n_keep]]

    def pool(self) -> list[Policy]:
        """The finalists and the static policy, for the confirmation."""
        pool = [self.cands[i] for i in self.alive]
        return pool if self.static in pool else pool + [self.static]


def _start(model: VisitorModel, exhibit_map: ExhibitMap, tour: str, s: SearchSettings) -> _Race:
    cands = candidates(exhibit_map, tour, s.rules)
    static = Policy(tuple(e.id for e in exhibit_map.tour(tour).exhibits), STATIC_RULE)
    branching = _can_branch(model, exhibit_map, tour, _seed(s.seed, tour, "check", 0))
    return _Race(tour, cands, static, _schedule(len(cands), s), branching, list(range(len(cands))), [_Acc() for _ in cands])


def _confirm(race: _Race, conf: list[_Acc]) -> tuple[TourReference, _Acc, _Acc]:
    """The winner on the confirmation data; (result, winner's sums, static's sums)."""
    pool = race.pool()
    win = _pick(conf)
    static = conf[pool.index(race.static)]
    ref = TourReference(
        tour=race.tour,
        best=pool[win],
        stats=conf[win].stats(),
        static=static.stats(),
        candidates=len(race.cands),
        rounds=tuple(race.rounds),
        finalists=tuple((p, a.stats()) for p, a in zip(pool, conf)),
    )
    return ref, conf[win], static


def _total_work(exhibit_map: ExhibitMap, s: SearchSettings) -> int:
    total = 0
    for tour in exhibit_map.tours:
        n = math.factorial(exhibit_map.tour(tour).n_exhibits) * len(s.rules)
        done = 0
        for cands, tours in _schedule(n, s):
            total += cands * (tours - done)
            done = tours
        total += (s.finalists + 1) * s.confirm_tours
    return total


def best_fixed(
    model: VisitorModel,
    exhibit_map: ExhibitMap,
    *,
    seed: int = 0,
    confirm_tours: int = 3000,
    first_tours: int = 30,
    growth: int = 4,
    keep: float = 0.1,
    finalists: int = 3,
    rules: Sequence[str] = MORE_RULES,
    workers: int | None = None,
    progress: bool = False,
    model_name: str = "",
) -> Reference:
    """Search the best fixed policy of every tour of the map (see the module's docstring)."""
    for rule in rules:
        gives_more(rule, None, False)  # ValueError for an unknown rule
    if confirm_tours < 2 or first_tours < 1 or growth < 1 or finalists < 1 or not 0 < keep <= 1:
        raise ValueError("need confirm_tours >= 2, first_tours >= 1, growth >= 1, finalists >= 1, 0 < keep <= 1")
    s = SearchSettings(seed, first_tours, growth, keep, finalists, confirm_tours, tuple(rules))
    started, cpu0 = time.perf_counter(), _cpu()
    runner = _Runner(model, exhibit_map, workers if workers is not None else min(2, os.cpu_count() or 1))
    bar = _Progress(_total_work(exhibit_map, s), progress)
    try:
        races = [_start(model, exhibit_map, tour, s) for tour in exhibit_map.tours]
        for r in range(max(len(race.rounds) for race in races)):
            racing = [race for race in races if r < len(race.rounds)]
            bar.describe(f"round {r + 1}: " + ", ".join(f"{x.tour} {len(x.alive)}" for x in racing))
            for race, sums in zip(racing, _run(runner, [x.batch(r, s.seed) for x in racing], 5, bar.update)):
                race.cut(r, sums, s)
        bar.describe("confirmation")
        seeds = {race.tour: [_seed(s.seed, race.tour, "confirm", i) for i in range(s.confirm_tours)] for race in races}
        batches = [_Batch(x.tour, seeds[x.tour], x.pool(), x.branching, True) for x in races]
        found = [_confirm(x, conf) for x, conf in zip(races, _run(runner, batches, 50, bar.update))]
    finally:
        bar.close()
        runner.close()
    pooled, static = _Acc(), _Acc()
    for _, win, st in found:
        pooled.merge(win)
        static.merge(st)
    return Reference(
        model=model_name or repr(model),
        exhibits=str(exhibit_map.source),
        tours={ref.tour: ref for ref, _, _ in found},
        pooled=pooled.stats(),
        static=static.stats(),
        settings=s,
        seconds=round(time.perf_counter() - started, 2),
        cpu_seconds=round(_cpu() - cpu0, 2),
    )


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the workers, once joined)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


# ------------------------------------------------------------------------------- cache


def cache_dir() -> Path:
    """`$PNPY_CACHE_DIR` or `~/.cache/pnpy/reference/`."""
    env = os.environ.get("PNPY_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "pnpy" / "reference"


def _source_of(obj: object) -> bytes:
    try:
        path = inspect.getsourcefile(type(obj))
        return Path(path).read_bytes() if path else b""
    except (TypeError, OSError):
        return b""


def _model_params(model: VisitorModel) -> str:
    """The model's parameters as text (a dataclass's fields; else its attributes)."""
    if dataclasses.is_dataclass(model):
        return repr(model)
    return repr(sorted((k, repr(v)) for k, v in vars(model).items())) if hasattr(model, "__dict__") else type(model).__name__


def cache_key(spec: str, params: Mapping[str, object], model: VisitorModel, exhibits_path: Path, settings: SearchSettings) -> str:
    """Hash of everything the reference depends on: model, map, the stand-in's code, settings."""
    h = hashlib.sha256()
    parts: Iterable[bytes] = (
        f"format {FORMAT_VERSION}".encode(),
        spec.encode(),
        json.dumps(params, sort_keys=True, default=str).encode(),
        _model_params(model).encode(),
        _source_of(model),
        exhibits_path.read_bytes(),
        json.dumps(dataclasses.asdict(settings), sort_keys=True).encode(),
        *(Path(inspect.getfile(m)).read_bytes() for m in _stand_in_modules()),
    )
    for part in parts:
        h.update(hashlib.sha256(part).digest())
    return h.hexdigest()[:32]


def _stand_in_modules() -> list[ModuleType]:
    from pnpy.museum import calibration, trace

    return [calibration, trace, sys.modules[__name__]]


def reference_for(
    model_spec: str = DEFAULT_MODEL,
    exhibits_path: str | Path | None = None,
    *,
    model_params: Mapping[str, object] | None = None,
    use_cache: bool = True,
    progress: bool = False,
    workers: int | None = None,
    **search: object,
) -> Reference:
    """The best fixed policy for a model spec and a map, from the cache when it is there.

    `search` takes `best_fixed`'s settings (seed, confirm_tours, first_tours, growth, keep,
    finalists, rules). The default model gets the map's appeal (`exhibits=`), as
    `python -m pnpy.museum.calibration --calibrate` does. Errors: VisitorModelError, ExhibitError.
    """
    path = Path(exhibits_path) if exhibits_path is not None else default_exhibits_path()
    params = map_params(model_spec, None if exhibits_path is None else str(exhibits_path), model_params)
    model = load_visitor_model(model_spec, **params)
    exhibit_map = load_exhibits(path)
    fields_ = {f.name for f in dataclasses.fields(SearchSettings)}
    unknown = set(search) - fields_
    if unknown:
        raise TypeError(f"unknown search settings: {', '.join(sorted(unknown))}")
    settings = SearchSettings(**{**search, "rules": tuple(search.get("rules", MORE_RULES))})  # type: ignore[arg-type]
    key = cache_key(model_spec, params, model, path, settings)
    file = cache_dir() / f"{key}.json"
    if use_cache and file.is_file():
        try:
            return Reference.from_json(file.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            pass  # a broken cache entry is searched again and overwritten
    kwargs = dataclasses.asdict(settings)
    ref = best_fixed(model, exhibit_map, workers=workers, progress=progress, model_name=model_spec, **kwargs)
    ref = dataclasses.replace(ref, key=key)
    if use_cache:
        _write_atomic(file, ref.to_json())
    return ref


def _write_atomic(file: Path, text: str) -> None:
    """Write via a temporary file, so that a reader never sees half a reference."""
    file.parent.mkdir(parents=True, exist_ok=True)
    tmp = file.with_name(f".{file.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, file)
