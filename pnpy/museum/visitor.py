"""Simulated museum visitors: the pluggable model interface and the default model.

A `VisitorModel` draws one `Visitor` per tour (`new_visitor(tour, rng)`); the simulator asks
that visitor, once per robot action and in order, how it responds (`respond(ctx)`): its
engagement over the action (about 1 Hz samples in [0, 1]), whether it asks for more at a
`describeExhibit`, and whether it presses stop (tour outcome `stopped`) or walks away
(`abandoned`) before the action ends. Models are pure Python and picked by a
"module:Class" spec (`load_visitor_model`), so a study can swap in its own.

`DefaultVisitorModel` is calibrated to what the paper reports of the static tours (about 18%
completed, most drop-outs early and at LOW engagement, a LOW first stop costing about 20
points of continuation); see docs/museum.md, "Visitor models", and
`python -m pnpy.museum.calibration --calibrate`.
"""

from __future__ import annotations

import importlib
import math
import random
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

from pnpy.core.levels import LEVELS, level_of  # re-exported: the visitor model's levels
from pnpy.museum.exhibits import ACTION_KINDS, ExhibitMap, Tour, action_kind, load_exhibits

__all__ = [
    "ACTION_KINDS",
    "DEFAULT_MODEL",
    "LEVELS",
    "ActionContext",
    "ActionRecord",
    "DefaultVisitor",
    "DefaultVisitorModel",
    "Visitor",
    "VisitorModel",
    "VisitorModelError",
    "VisitorResponse",
    "action_kind",
    "check_response",
    "level_of",
    "load_visitor_model",
    "map_params",
    "visitor_model_for_map",
    "mean_engagement",
]

DEFAULT_MODEL = "pnpy.museum.visitor:DefaultVisitorModel"


# ----------------------------------------------------------------------------- interface


@dataclass(frozen=True)
class ActionRecord:
    """An earlier action of the same tour, as the visitor lived it."""

    action: str
    kind: str
    exhibit: int | None
    duration: float
    """Seconds it actually lasted (shorter than nominal when the visitor dropped out)."""
    mean_engagement: float | None
    asked_more: bool = False


@dataclass(frozen=True)
class ActionContext:
    """What a visitor is told about the action the robot starts.

    `exhibit` is the exhibit concerned: the current one for describeExhibit and
    describeMoreExhibit, the target for gotoExhibit, None otherwise. `stop_index` is the
    stop the action belongs to: 0 before the first exhibit (doNothing, describeTour), k for the
    walk to the k-th exhibit and for its descriptions, the number of stops made for endTour
    (that is: how many gotoExhibit actions this tour has started, this one included).
    `duration` is nominal (speech length or walking distance); `asked_more` says whether the
    visitor asked for more at the last describeExhibit (so a describeMoreExhibit with
    `asked_more=False` is unrequested).
    """

    tour: str
    action: str
    kind: str
    exhibit: int | None
    t_start: float
    duration: float
    stop_index: int
    n_exhibits: int
    history: tuple[ActionRecord, ...] = ()
    asked_more: bool = False

    @property
    def t_end(self) -> float:
        return self.t_start + self.duration


@dataclass(frozen=True)
class VisitorResponse:
    """How the visitor lives one action.

    `samples` are (t, engagement) pairs within [t_start, end], where end is `stop_at` or
    `leave_at` when set, else t_start + duration. At most one of `stop_at` (presses stop:
    outcome `stopped`) and `leave_at` (walks away: outcome `abandoned`) is set, inside the
    action's span. `asks_more` only means something for describeExhibit.
    """

    samples: tuple[tuple[float, float], ...]
    asks_more: bool = False
    stop_at: float | None = None
    leave_at: float | None = None

    @property
    def outcome(self) -> str | None:
        """`stopped`, `abandoned`, or None when the visitor stays to the end of the action."""
        if self.stop_at is not None:
            return "stopped"
        return "abandoned" if self.leave_at is not None else None

    @property
    def dropped_at(self) -> float | None:
        return self.stop_at if self.stop_at is not None else self.leave_at


@runtime_checkable
class Visitor(Protocol):
    """One simulated visitor for one tour; `respond` is called once per action, in order."""

    def respond(self, ctx: ActionContext) -> VisitorResponse: ...


@runtime_checkable
class VisitorModel(Protocol):
    """Draws visitors; all randomness of a visitor comes from `rng` (same seed, same visitor)."""

    def new_visitor(self, tour: str, rng: random.Random) -> Visitor: ...


class VisitorModelError(ValueError):
    """A visitor model spec that cannot be loaded or a response that breaks the interface."""


def load_visitor_model(spec: str = DEFAULT_MODEL, **params: object) -> VisitorModel:
    """Import "module:Class" or "path/to/file.py:Class" and build it with `params`.

    A file path (ending in .py or containing a path separator; relative to the current
    directory or absolute) is imported once per resolved path under a module name of its own,
    so test fixtures and one-off models need not be installed; its folder is on `sys.path`
    only while it is imported. Any failure is a one-line VisitorModelError.
    """
    module_name, sep, attr = spec.rpartition(":")
    if not sep or not module_name or not attr:
        raise VisitorModelError(
            f"visitor model {spec!r}: expected 'module:Class' or 'path/to/file.py:Class', e.g. {DEFAULT_MODEL!r}"
        )
    if module_name.endswith(".py") or "/" in module_name or "\\" in module_name:
        import hashlib
        from importlib.util import module_from_spec, spec_from_file_location
        from pathlib import Path

        path = Path(module_name).expanduser().resolve()
        if not path.is_file():
            raise VisitorModelError(f"visitor model {spec!r}: no such file {module_name!r}")
        digest = hashlib.sha1(str(path).encode("utf-8")).hexdigest()[:12]
        unique = "_pnpy_visitor_file_" + "".join(c if c.isalnum() else "_" for c in path.stem) + "_" + digest
        module = sys.modules.get(unique)
        if module is None:
            file_spec = spec_from_file_location(unique, path)
            if file_spec is None or file_spec.loader is None:
                raise VisitorModelError(f"visitor model {spec!r}: cannot import {module_name!r}")
            module = module_from_spec(file_spec)
            sys.modules[unique] = module  # dataclasses and pickle look classes up by module name
            folder = str(path.parent)
            sys.path.insert(0, folder)
            try:
                file_spec.loader.exec_module(module)
            except Exception as exc:  # noqa: BLE001 - any error in the file is a load failure
                del sys.modules[unique]
                first = str(exc).splitlines()[0] if str(exc) else ""
                raise VisitorModelError(
                    f"visitor model {spec!r}: cannot import {module_name!r}: {type(exc).__name__}: {first}"
                ) from None
            finally:
                if folder in sys.path:
                    sys.path.remove(folder)
    else:
        try:
            module = importlib.import_module(module_name)
        except ImportError as exc:
            raise VisitorModelError(f"visitor model {spec!r}: cannot import {module_name!r}: {exc}") from None
    try:
        factory = getattr(module, attr)
    except AttributeError:
        raise VisitorModelError(f"visitor model {spec!r}: module {module_name!r} has no {attr!r}") from None
    try:
        model: VisitorModel = factory(**params)  # user code: checked for new_visitor below
    except TypeError as exc:
        raise VisitorModelError(f"visitor model {spec!r}: bad parameters: {exc}") from None
    if not callable(getattr(model, "new_visitor", None)):
        raise VisitorModelError(f"visitor model {spec!r}: {attr} has no new_visitor(tour, rng)")
    return model


def visitor_model_for_map(spec: str = DEFAULT_MODEL, exhibits: str | None = None, **params: object) -> VisitorModel:
    """`load_visitor_model`, with the default model reading its appeals from `exhibits` when a
    map is given (so its visitors like the exhibits of that gallery). One rule for the study,
    the calibration and the reference search."""
    return load_visitor_model(spec, **map_params(spec, exhibits, params))


def map_params(spec: str, exhibits: str | None, params: Mapping[str, object] | None = None) -> dict[str, object]:
    """The parameters `visitor_model_for_map` builds a model with (the default model gets
    `exhibits=`; other models read their own maps)."""
    out = dict(params or {})
    if exhibits is not None and spec == DEFAULT_MODEL:
        out.setdefault("exhibits", str(exhibits))
    return out


def mean_engagement(samples: Sequence[tuple[float, float]]) -> float | None:
    """Mean of the engagement samples (None without samples)."""
    if not samples:
        return None
    return sum(v for _, v in samples) / len(samples)


def check_response(ctx: ActionContext, resp: VisitorResponse, slack: float = 1e-9) -> None:
    """Raise VisitorModelError if a response breaks the interface (for custom models' tests)."""
    lo, hi = ctx.t_start - slack, ctx.t_end + slack
    if resp.stop_at is not None and resp.leave_at is not None:
        raise VisitorModelError(f"{ctx.action}: both stop_at and leave_at are set")
    end = resp.dropped_at
    if end is not None and not lo <= end <= hi:
        raise VisitorModelError(f"{ctx.action}: drop-out at {end} outside [{ctx.t_start}, {ctx.t_end}]")
    last = hi if end is None else end + slack
    for t, v in resp.samples:
        if not (lo <= t <= last):
            raise VisitorModelError(f"{ctx.action}: sample at t={t} outside [{ctx.t_start}, {last}]")
        if not (0.0 <= v <= 1.0) or math.isnan(v):
            raise VisitorModelError(f"{ctx.action}: engagement {v} outside [0, 1]")


# ------------------------------------------------------------------------- default model


@dataclass(frozen=True)
class DefaultVisitorModel:
    """The default visitor model; every field is a documented, tunable parameter.

    A visitor has a latent engagement E that relaxes, second by second, toward a target set by
    the action: the visitor's interest (drawn per visitor), raised by exhibits they like and by
    extra information they asked for, lowered by walks and (for the less engaged) unrequested
    extra information; plus a small random drift. Each second they drop out with hazard
    `base_hazard * exp(hazard_slope * (0.5 - E)) * early * kind * boredom`: larger at low E,
    at the first stops, during walks, and the longer a walk or speech lasts past their
    patience. Samples are E plus a per-action view offset and per-sample noise, clipped to [0, 1].
    """

    # who the visitors are (drawn per visitor)
    interest_mean: float = 0.50
    """Mean of a visitor's interest, the level their engagement settles to."""
    interest_sd: float = 0.20
    start_sd: float = 0.08
    """Spread of the engagement at the start of the tour around the interest."""
    patience_sd: float = 0.45
    """Log-normal spread of patience (1 = typical): how long they stand a walk or a speech."""
    taste_sd: float = 0.15
    """Per-visitor spread of how much they like each exhibit around its appeal."""
    curiosity_sd: float = 0.8
    """Per-visitor spread (logit) of the tendency to ask for more."""

    # how engagement moves
    relax_seconds: float = 35.0
    """Time constant of E toward the action's target."""
    drift_sd: float = 0.012
    """Random walk of E per second."""
    like_weight: float = 0.45
    """Target shift per unit of (liking - 0.5) while an exhibit is described."""
    intro_gain: float = 0.03
    walk_drop: float = 0.14
    """Target lowered during walks (the visitor follows the robot's back)."""
    wait_drop: float = 0.08
    more_gain: float = 0.10
    """Target raised by extra information the visitor asked for."""
    unrequested_drop: float = 0.06
    unrequested_slope: float = 0.6
    """Unrequested extra: target shifts by slope * (E - pivot) - drop (the engaged like it)."""
    unrequested_pivot: float = 0.55
    goodbye_gain: float = 0.05

    # when they drop out (hazard per second)
    base_hazard: float = 0.0014
    hazard_slope: float = 3.5
    """Hazard multiplies by exp(slope * (0.5 - E)): low engagement loses people."""
    early_boost: float = 2.0
    early_decay: float = 1.2
    """Hazard multiplies by 1 + boost * exp(-stop_index / decay): most leave early."""
    walk_hazard: float = 1.6
    wait_hazard: float = 1.5
    requested_hazard: float = 0.4
    """Hazard multiplier while hearing extra information they asked for."""
    speech_attention: float = 95.0
    walk_attention: float = 45.0
    unrequested_attention: float = 40.0
    """Seconds (times patience) after which boredom doubles the hazard, per kind of action."""
    stop_share_speech: float = 0.40
    stop_share_walk: float = 0.15
    """Share of drop-outs that press stop (the rest walk away), during speech and walks/waits."""

    # asking for more
    ask_bias: float = -1.3
    ask_slope: float = 4.0
    ask_like: float = 2.0

    # what the camera sees
    sample_sd: float = 0.10
    action_sd: float = 0.22
    walk_view_bias: float = -0.04

    exhibits: str | None = None
    """Exhibit map giving each exhibit's appeal (default plans/museum/exhibits.data.yaml)."""
    appeal: Mapping[str, Sequence[float]] | None = field(default=None, compare=False)
    """Appeal per tour (index k-1 for exhibit k); overrides the map when given."""

    def appeal_of(self, tour: str) -> tuple[float, ...]:
        """Appeal of the tour's exhibits (empty when unknown: every exhibit counts as 0.5)."""
        if self.appeal is not None:
            return tuple(float(a) for a in self.appeal.get(tour, ()))
        return _map_appeal(self.exhibits).get(tour, ())

    def new_visitor(self, tour: str, rng: random.Random) -> DefaultVisitor:
        """Draw a visitor for `tour`; all its randomness comes from `rng`."""
        return DefaultVisitor(self, tour, self.appeal_of(tour), rng)


_APPEAL_CACHE: dict[str | None, dict[str, tuple[float, ...]]] = {}


def _appeal_by_id(tour: Tour) -> tuple[float, ...]:
    """Appeal indexed by id - 1, up to the largest id (an id the tour lacks: 0.5)."""
    by_id = {e.id: e.appeal for e in tour.exhibits}
    return tuple(by_id.get(k, 0.5) for k in range(1, max(by_id) + 1))


def _map_appeal(path: str | None) -> dict[str, tuple[float, ...]]:
    """Appeal per tour from an exhibit map (cached per path)."""
    if path not in _APPEAL_CACHE:
        m: ExhibitMap = load_exhibits(path)
        _APPEAL_CACHE[path] = {name: _appeal_by_id(t) for name, t in m.tours.items()}
    return _APPEAL_CACHE[path]


class DefaultVisitor:
    """One visitor of the default model; keeps its latent engagement between actions."""

    def __init__(self, model: DefaultVisitorModel, tour: str, appeal: Sequence[float], rng: random.Random) -> None:
        p = model
        self.model = model
        self.tour = tour
        self.interest = min(0.95, max(0.05, rng.gauss(p.interest_mean, p.interest_sd)))
        self.patience = math.exp(rng.gauss(0.0, p.patience_sd))
        self.curiosity = rng.gauss(0.0, p.curiosity_sd)
        self.liking = tuple(min(1.0, max(0.0, a + rng.gauss(0.0, p.taste_sd))) for a in appeal)
        self.engagement = min(1.0, max(0.0, self.interest + rng.gauss(0.0, p.start_sd)))
        self._rng = random.Random(rng.getrandbits(64))

    def like(self, exhibit: int | None) -> float:
        """How much this visitor likes exhibit k (0.5 when unknown)."""
        if exhibit is None or not 1 <= exhibit <= len(self.liking):
            return 0.5
        return self.liking[exhibit - 1]

    def _target(self, ctx: ActionContext) -> float:
        p, kind = self.model, ctx.kind
        base = self.interest
        if kind == "describeTour":
            return base + p.intro_gain
        if kind == "gotoExhibit":
            return base - p.walk_drop
        if kind == "doNothing":
            return base - p.wait_drop
        if kind == "endTour":
            return base + p.goodbye_gain
        liked = base + p.like_weight * (self.like(ctx.exhibit) - 0.5)
        if kind == "describeMoreExhibit":
            if ctx.asked_more:
                return liked + p.more_gain
            return liked + p.unrequested_slope * (self.engagement - p.unrequested_pivot) - p.unrequested_drop
        return liked

    def _hazard_factors(self, ctx: ActionContext) -> tuple[float, float | None, float]:
        """(kind multiplier, attention seconds or None, share of drop-outs that press stop)."""
        p, kind = self.model, ctx.kind
        if kind == "gotoExhibit":
            return p.walk_hazard, p.walk_attention * self.patience, p.stop_share_walk
        if kind == "doNothing":
            return p.wait_hazard, None, p.stop_share_walk
        if kind == "endTour":
            return 0.0, None, 0.0  # the goodbye is never interrupted
        if kind == "describeMoreExhibit":
            if ctx.asked_more:
                return p.requested_hazard, p.speech_attention * self.patience, p.stop_share_speech
            return 1.0, p.unrequested_attention * self.patience, p.stop_share_speech
        return 1.0, p.speech_attention * self.patience, p.stop_share_speech

    def respond(self, ctx: ActionContext) -> VisitorResponse:
        """Live one action second by second: engagement, then a possible drop-out."""
        p, rng = self.model, self._rng
        duration = max(0.0, float(ctx.duration))
        n = max(1, int(round(duration)))
        dt = duration / n
        target = self._target(ctx)
        pull = 1.0 - math.exp(-dt / p.relax_seconds) if dt > 0 else 0.0
        kind_mult, attention, stop_share = self._hazard_factors(ctx)
        early = 1.0 + p.early_boost * math.exp(-ctx.stop_index / p.early_decay)
        offset = rng.gauss(p.walk_view_bias if ctx.kind == "gotoExhibit" else 0.0, p.action_sd)
        samples: list[tuple[float, float]] = []
        e = self.engagement
        for i in range(n):
            e += (target - e) * pull + rng.gauss(0.0, p.drift_sd * math.sqrt(dt))
            e = min(1.0, max(0.0, e))
            t_mid = ctx.t_start + (i + 0.5) * dt
            if kind_mult > 0.0 and dt > 0:
                bored = 1.0 if attention is None else 1.0 + ((i + 0.5) * dt / attention) ** 2
                rate = p.base_hazard * math.exp(p.hazard_slope * (0.5 - e)) * early * kind_mult * bored
                if rng.random() < 1.0 - math.exp(-rate * dt):
                    t_drop = ctx.t_start + (i + rng.random()) * dt
                    if t_drop >= t_mid:
                        samples.append((t_mid, _clip(e + offset + rng.gauss(0.0, p.sample_sd))))
                    self.engagement = e
                    if rng.random() < stop_share:
                        return VisitorResponse(tuple(samples), stop_at=t_drop)
                    return VisitorResponse(tuple(samples), leave_at=t_drop)
            samples.append((t_mid, _clip(e + offset + rng.gauss(0.0, p.sample_sd))))
        self.engagement = e
        asks = False
        if ctx.kind == "describeExhibit":
            logit = p.ask_bias + p.ask_slope * (e - 0.5) + p.ask_like * (self.like(ctx.exhibit) - 0.5) + self.curiosity
            asks = rng.random() < 1.0 / (1.0 + math.exp(-logit))
        return VisitorResponse(tuple(samples), asks_more=asks)


def _clip(v: float) -> float:
    return 0.0 if v < 0.0 else 1.0 if v > 1.0 else v

