"""The exhibit map of the museum study: tours, exhibit positions, text lengths, timings.

`load_exhibits(path)` reads `plans/museum/exhibits.data.yaml` into an `ExhibitMap`, whose helpers
give the nominal duration of every tour action: walking (`walk_seconds`, from the distance and
the robot's speed) and talking (`speech_seconds`, from the word counts and the speech rate).
The simulator uses these as the `duration` of each action; errors name file:line:col.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from pnpy.core.diagnostics import Location, PlanError
from pnpy.core.located_yaml import Node, load_located

__all__ = [
    "ACTION_KINDS",
    "Exhibit",
    "ExhibitError",
    "ExhibitMap",
    "Tour",
    "action_kind",
    "default_exhibits_path",
    "load_exhibits",
]

#: The kinds of tour action (paper, Table I); `gotoExhibit_k` is of kind gotoExhibit.
ACTION_KINDS: tuple[str, ...] = (
    "doNothing",
    "describeTour",
    "gotoExhibit",
    "describeExhibit",
    "describeMoreExhibit",
    "endTour",
)

_GOTO = re.compile(r"^gotoExhibit_(\d+)$")


class ExhibitError(PlanError):
    """An exhibit map that cannot be read or a question it cannot answer, located when known."""


def action_kind(action: str) -> tuple[str, int | None]:
    """(kind, target exhibit) of an action name: `gotoExhibit_3` -> ("gotoExhibit", 3)."""
    match = _GOTO.match(action)
    if match:
        return "gotoExhibit", int(match.group(1))
    if action in ACTION_KINDS and action != "gotoExhibit":
        return action, None
    raise ValueError(f"unknown tour action {action!r}; expected gotoExhibit_<k> or one of {', '.join(ACTION_KINDS)}")


@dataclass(frozen=True)
class Exhibit:
    """One exhibit of a tour: its number in the static order, where it is, how long its texts are."""

    id: int
    name: str
    position: tuple[float, float]
    words: int
    more_words: int
    appeal: float = 0.5
    """How much visitors tend to like it (0..1); only simulated visitors use it."""


@dataclass(frozen=True)
class Tour:
    """A guided tour: its introduction and its exhibits in the static order.

    Ids are usually 1..n in that order; they need not be: an exhibit keeps its id when another
    goes on loan, and a new one takes a new id, so a store's steps keep their meaning
    (docs/learning.md, "When the plans change")."""

    name: str
    title: str
    intro_words: int
    exhibits: tuple[Exhibit, ...]
    start: tuple[float, float]

    @property
    def n_exhibits(self) -> int:
        return len(self.exhibits)

    @property
    def ids(self) -> tuple[int, ...]:
        """The exhibits' ids in the static order."""
        return tuple(e.id for e in self.exhibits)

    def exhibit(self, k: int) -> Exhibit:
        """The exhibit with id k (the k of gotoExhibit_k)."""
        for e in self.exhibits:
            if e.id == k:
                return e
        raise KeyError(f"tour {self.name!r} has exhibits {', '.join(map(str, self.ids))}, not {k}")


@dataclass(frozen=True)
class ExhibitMap:
    """All tours of the museum plus the robot's speed and voice; answers nominal durations."""

    tours: Mapping[str, Tour]
    robot_speed: float = 0.4
    speech_rate: float = 2.3
    path_factor: float = 1.0
    wait_seconds: float = 5.0
    goodbye_words: int = 18
    source: str = "<exhibits>"
    extra: Mapping[str, object] = field(default_factory=dict)

    def tour(self, name: str) -> Tour:
        """The tour called `name` (KeyError naming the known tours otherwise)."""
        try:
            return self.tours[name]
        except KeyError:
            raise KeyError(f"{self.source}: no tour {name!r}; tours: {', '.join(self.tours)}") from None

    def distance(self, tour: str, from_exhibit: int | None, to_exhibit: int) -> float:
        """Metres walked from an exhibit (None: the tour's start) to another, path factor included."""
        t = self.tour(tour)
        a = t.start if from_exhibit is None else t.exhibit(from_exhibit).position
        b = t.exhibit(to_exhibit).position
        return self.path_factor * math.dist(a, b)

    def walk_seconds(self, tour: str, from_exhibit: int | None, to_exhibit: int) -> float:
        """Nominal duration of gotoExhibit_<to> from `from_exhibit` (None: the start point)."""
        return self.distance(tour, from_exhibit, to_exhibit) / self.robot_speed

    def speech_seconds(self, tour: str, action: str, exhibit: int | None = None) -> float:
        """Nominal duration of a non-moving action (kind or name); `exhibit` for describe*.

        doNothing is a short wait, describeTour the introduction, describeExhibit and
        describeMoreExhibit the texts of `exhibit`, endTour a short goodbye.
        """
        kind, _ = action_kind(action) if action != "gotoExhibit" else ("gotoExhibit", None)
        t = self.tour(tour)
        if kind == "doNothing":
            return float(self.wait_seconds)
        if kind == "describeTour":
            return t.intro_words / self.speech_rate
        if kind == "endTour":
            return self.goodbye_words / self.speech_rate
        if kind == "gotoExhibit":
            raise ValueError("gotoExhibit moves the robot: use walk_seconds(tour, from, to)")
        if exhibit is None:
            raise ValueError(f"{kind} needs the exhibit being described")
        e = t.exhibit(exhibit)
        words = e.words if kind == "describeExhibit" else e.more_words
        return words / self.speech_rate

    def nominal_seconds(self, tour: str, action: str, current: int | None = None) -> float:
        """Nominal duration of any action name, the robot being at exhibit `current` (None: start)."""
        kind, target = action_kind(action)
        if kind == "gotoExhibit":
            assert target is not None
            return self.walk_seconds(tour, current, target)
        return self.speech_seconds(tour, kind, current)


# ------------------------------------------------------------------------------- loading


def default_exhibits_path() -> Path:
    """`plans/museum/exhibits.data.yaml` of this checkout."""
    return Path(__file__).resolve().parents[2] / "plans" / "museum" / "exhibits.data.yaml"


def load_exhibits(path: str | Path | None = None) -> ExhibitMap:
    """Read an exhibit map (default: `default_exhibits_path()`); ExhibitError names file:line:col."""
    p = Path(path) if path is not None else default_exhibits_path()
    source = str(p)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ExhibitError(f"cannot read exhibit map: {exc.strerror or exc}", Location(source)) from None
    root = load_located(text, source)
    if root is None or not root.is_mapping:
        raise ExhibitError("an exhibit map is a mapping with `tours:`", root.loc if root else Location(source))
    return _parse_map(root, source)


_TOP_KEYS = {"units", "robot_speed", "speech_rate", "path_factor", "wait_seconds", "goodbye_words", "start", "tours"}
_TOUR_KEYS = {"title", "intro_words", "exhibits", "start"}
_EXHIBIT_KEYS = {"id", "name", "position", "words", "more_words", "appeal"}


def _unknown(node: Node, allowed: set[str], what: str) -> None:
    for key, child in node.value.items():
        if key not in allowed:
            raise ExhibitError(
                f"unknown key {key!r} in {what}; allowed: {', '.join(sorted(allowed))}", child.key_loc or child.loc
            )


def _number(node: Node | None, what: str, where: Location, *, positive: bool = True, default: float | None = None) -> float:
    if node is None:
        if default is None:
            raise ExhibitError(f"{what} is missing", where)
        return default
    v = node.value
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ExhibitError(f"{what} must be a number, got {v!r}", node.loc)
    if positive and v <= 0:
        raise ExhibitError(f"{what} must be > 0, got {v!r}", node.loc)
    return float(v)


def _words(node: Node | None, what: str, where: Location) -> int:
    if node is None:
        raise ExhibitError(f"{what} is missing", where)
    v = node.value
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise ExhibitError(f"{what} must be a whole number of words >= 0, got {v!r}", node.loc)
    return int(v)


def _point(node: Node | None, what: str, where: Location) -> tuple[float, float]:
    if node is None:
        raise ExhibitError(f"{what} is missing", where)
    if not isinstance(node.value, list) or len(node.value) != 2:
        raise ExhibitError(f"{what} must be [x, y] in metres", node.loc)
    x, y = (_number(c, what, node.loc, positive=False) for c in node.value)
    return (x, y)


def _parse_map(root: Node, source: str) -> ExhibitMap:
    top = root.value
    _unknown(root, _TOP_KEYS, "the exhibit map")
    start = _point(top.get("start"), "start", root.loc) if "start" in top else (0.0, 0.0)
    tours_node = top.get("tours")
    if tours_node is None or not tours_node.is_mapping or not tours_node.value:
        raise ExhibitError("`tours:` must map tour names to tours", tours_node.loc if tours_node else root.loc)
    tours = {name: _parse_tour(name, node, start) for name, node in tours_node.value.items()}
    return ExhibitMap(
        tours=tours,
        robot_speed=_number(top.get("robot_speed"), "robot_speed", root.loc, default=0.4),
        speech_rate=_number(top.get("speech_rate"), "speech_rate", root.loc, default=2.3),
        path_factor=_number(top.get("path_factor"), "path_factor", root.loc, default=1.0),
        wait_seconds=_number(top.get("wait_seconds"), "wait_seconds", root.loc, default=5.0),
        goodbye_words=int(_words(top["goodbye_words"], "goodbye_words", root.loc)) if "goodbye_words" in top else 18,
        source=source,
        extra={"units": top["units"].plain()} if "units" in top else {},
    )


def _parse_tour(name: str, node: Node, default_start: tuple[float, float]) -> Tour:
    if not node.is_mapping:
        raise ExhibitError(f"tour {name!r} must be a mapping with intro_words and exhibits", node.loc)
    _unknown(node, _TOUR_KEYS, f"tour {name!r}")
    fields = node.value
    items = fields.get("exhibits")
    if items is None or not isinstance(items.value, list) or not items.value:
        raise ExhibitError(f"tour {name!r} needs a non-empty list of exhibits", items.loc if items else node.loc)
    exhibits = tuple(_parse_exhibit(name, item) for item in items.value)
    seen: set[int] = set()
    for e, item in zip(exhibits, items.value):
        if e.id in seen:
            raise ExhibitError(f"tour {name!r}: two exhibits with id {e.id} (an id is the k of gotoExhibit_k)", item.loc)
        seen.add(e.id)
    title = fields.get("title")
    return Tour(
        name=name,
        title=str(title.value) if title is not None else name,
        intro_words=_words(fields.get("intro_words"), f"tour {name!r}: intro_words", node.loc),
        exhibits=exhibits,
        start=_point(fields["start"], f"tour {name!r}: start", node.loc) if "start" in fields else default_start,
    )


def _parse_exhibit(tour: str, node: Node) -> Exhibit:
    if not node.is_mapping:
        raise ExhibitError(f"tour {tour!r}: an exhibit is a mapping with id, name, position, words, more_words", node.loc)
    _unknown(node, _EXHIBIT_KEYS, f"an exhibit of tour {tour!r}")
    f = node.value
    ident = f.get("id")
    if ident is None or isinstance(ident.value, bool) or not isinstance(ident.value, int):
        raise ExhibitError(f"tour {tour!r}: exhibit id must be a whole number", ident.loc if ident else node.loc)
    what = f"tour {tour!r}, exhibit {ident.value}"
    name = f.get("name")
    if name is None or not str(name.value or "").strip():
        raise ExhibitError(f"{what}: name is missing", name.loc if name else node.loc)
    appeal = _number(f.get("appeal"), f"{what}: appeal", node.loc, positive=False, default=0.5)
    if not 0.0 <= appeal <= 1.0:
        raise ExhibitError(f"{what}: appeal must be within [0, 1], got {appeal}", f["appeal"].loc)
    return Exhibit(
        id=ident.value,
        name=str(name.value),
        position=_point(f.get("position"), f"{what}: position", node.loc),
        words=_words(f.get("words"), f"{what}: words", node.loc),
        more_words=_words(f.get("more_words"), f"{what}: more_words", node.loc),
        appeal=appeal,
    )
