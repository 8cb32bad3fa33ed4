"""The best fixed policy per tour (pnpy.museum.reference) and `pnpy museum best-fixed`."""

from __future__ import annotations

import json
import random
import textwrap
import time

import pytest

from pnpy.museum import reference as ref_mod
from pnpy.museum.calibration import MORE_RULES, gives_more, simulate_tour
from pnpy.museum.exhibits import Exhibit, ExhibitMap, Tour
from pnpy.museum.reference import Policy, Reference, best_fixed, candidates, evaluate, reference_for, wilson
from pnpy.museum.visitor import DEFAULT_MODEL, DefaultVisitorModel, VisitorResponse
from tests.helpers import run_cli

#: Exhibits on a line; the static order 1, 2, 3 zigzags (30 m, 2 m, 16 m from the start), the
#: nearest order 2, 3, 1 walks 30 m in all instead of 72 m.
ZIGZAG = [(30.0, 0.0), (2.0, 0.0), (16.0, 0.0)]
LINE = [(4.0, 0.0), (8.0, 0.0), (12.0, 0.0)]
SMALL = dict(first_tours=12, confirm_tours=300, workers=1)


def _tour(name: str, positions) -> Tour:
    exhibits = tuple(Exhibit(k, f"e{k}", p, 120, 100, 0.5) for k, p in enumerate(positions, start=1))
    return Tour(name, name, 80, exhibits, (0.0, 0.0))


def _map(**tours) -> ExhibitMap:
    return ExhibitMap({name: _tour(name, pos) for name, pos in tours.items()}, robot_speed=0.4, speech_rate=2.3)


def _model(exhibit_map: ExhibitMap) -> DefaultVisitorModel:
    return DefaultVisitorModel(appeal={name: (0.5,) * t.n_exhibits for name, t in exhibit_map.tours.items()})


def _write_map(path, positions, words: int = 120) -> str:
    items = "\n".join(
        f"      - {{id: {k}, name: e{k}, position: [{x}, {y}], words: {words}, more_words: 100, appeal: 0.5}}"
        for k, (x, y) in enumerate(positions, start=1)
    )
    path.write_text(f"start: [0, 0]\ntours:\n  zig:\n    intro_words: 80\n    exhibits:\n{items}\n")
    return str(path)


@pytest.fixture()
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("PNPY_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


# ----------------------------------------------------------------------- the stand-in


def test_rules_read_only_level_and_request():
    table = {
        "asked": [False, True, False, True, False, True],
        "always": [True] * 6,
        "never": [False] * 6,
        "engaged": [False, False, True, True, True, True],
        "high": [False, False, False, False, True, True],
        "asked_or_high": [False, True, False, True, True, True],
        "asked_and_engaged": [False, False, False, True, False, True],
    }
    assert set(table) == set(MORE_RULES)
    cases = [(lv, asked) for lv in ("LOW", "MEDIUM", "HIGH") for asked in (False, True)]
    for rule, expected in table.items():
        assert [gives_more(rule, lv, a) for lv, a in cases] == expected, rule
    assert not gives_more("engaged", None, False)
    with pytest.raises(ValueError, match="unknown describe-more rule"):
        gives_more("sometimes", "LOW", True)


def test_branched_tours_equal_plain_ones():
    """Cloning the tour where candidates part gives exactly simulate_tour's tour of each."""
    m = _map(zig=ZIGZAG)
    model = _model(m)
    cands = candidates(m, "zig")
    assert len(cands) == 6 * len(MORE_RULES) and cands[0] == Policy((1, 2, 3), MORE_RULES[0])
    for seed in range(8):
        branched = evaluate(model, m, "zig", seed, cands)
        plain = [simulate_tour(model, m, "zig", random.Random(seed), list(c.order), c.rule) for c in cands]
        assert branched == plain


class _Leaky:
    """Visitors that share a counter outside their state: cloning cannot copy them faithfully."""

    calls = 0

    def new_visitor(self, tour, rng):
        return self

    def respond(self, ctx):
        _Leaky.calls += 1
        level = 0.9 if _Leaky.calls % 3 else 0.1
        return VisitorResponse(((ctx.t_start, level),), asks_more=_Leaky.calls % 2 == 0)


def test_unfaithful_clones_fall_back_to_plain_simulation():
    m = _map(zig=ZIGZAG)
    assert not ref_mod._can_branch(_Leaky(), m, "zig", 0)
    assert ref_mod._can_branch(_model(m), m, "zig", 0)


def test_wilson_interval():
    lo, hi = wilson(5, 10)
    assert lo == pytest.approx(1 - hi) and lo < 0.5 < hi
    assert wilson(0, 20)[0] == 0.0 and 0.1 < wilson(0, 20)[1] < 0.2
    assert wilson(0, 0) == (0.0, 1.0)


# --------------------------------------------------------------------------- search


def test_search_finds_the_short_order():
    m = _map(zig=ZIGZAG)
    ref = best_fixed(_model(m), m, seed=1, **SMALL)
    zig = ref.tours["zig"]
    assert zig.best.order == (2, 3, 1)
    assert zig.stats.exhibits_ci[0] > zig.static.exhibits_ci[1]  # clearly better than static
    assert zig.candidates == 6 * len(MORE_RULES) and zig.rounds[0] == (42, 12)
    assert zig.stats.completion_rate <= zig.stats.ended_rate
    assert ref.pooled == zig.stats and ref.static == zig.static  # one tour: pooled is that tour
    assert ref.relative_change()["exhibits"] > 10


def test_winner_is_at_least_as_good_as_static_on_the_confirmation():
    """Also where static is already the shortest order (line): static may win, never lose."""
    m = _map(zig=ZIGZAG, line=LINE)
    ref = best_fixed(_model(m), m, seed=2, **SMALL)
    for t in ref.tours.values():
        static = dict(t.finalists)[Policy((1, 2, 3), "asked")]
        assert static == t.static and t.static.tours == 300
        best_ex = max(s.exhibits_mean for _, s in t.finalists)
        assert t.stats.exhibits_mean >= t.static.exhibits_mean or t.stats.completion_rate >= t.static.completion_rate
        assert t.stats.exhibits_mean >= best_ex - (t.stats.exhibits_ci[1] - t.stats.exhibits_ci[0])
    assert ref.pooled.tours == ref.static.tours == 600
    assert ref.pooled.exhibits_mean >= ref.static.exhibits_mean


def test_search_is_deterministic_with_workers():
    m = _map(zig=ZIGZAG)
    one = best_fixed(_model(m), m, seed=3, first_tours=10, confirm_tours=200, workers=1)
    two = best_fixed(_model(m), m, seed=3, first_tours=10, confirm_tours=200, workers=2)
    assert one.tours == two.tours and one.pooled == two.pooled


def test_json_round_trips():
    m = _map(zig=ZIGZAG)
    ref = best_fixed(_model(m), m, seed=4, first_tours=8, confirm_tours=100, workers=1)
    again = Reference.from_json(ref.to_json())
    assert again == ref
    with pytest.raises(ValueError, match="not a best-fixed reference"):
        Reference.from_json('{"model": 1}')


# ---------------------------------------------------------------------------- cache


def test_cache_hit_then_miss_when_the_map_changes(tmp_path, cache, monkeypatch):
    path = _write_map(tmp_path / "zig.yaml", ZIGZAG)
    first = reference_for(DEFAULT_MODEL, path, first_tours=8, confirm_tours=100, workers=1)
    assert first.key and (cache / f"{first.key}.json").is_file()
    assert first.tours["zig"].best.order == (2, 3, 1)

    calls = []
    real = ref_mod.best_fixed
    monkeypatch.setattr(ref_mod, "best_fixed", lambda *a, **k: calls.append(1) or real(*a, **k))
    started = time.perf_counter()
    second = reference_for(DEFAULT_MODEL, path, first_tours=8, confirm_tours=100, workers=1)
    assert second == first and not calls and time.perf_counter() - started < 1.0

    reference_for(DEFAULT_MODEL, path, first_tours=8, confirm_tours=120, workers=1)  # other settings
    assert len(calls) == 1
    _write_map(tmp_path / "zig.yaml", ZIGZAG, words=100)  # same path, other content
    changed = reference_for(DEFAULT_MODEL, path, first_tours=8, confirm_tours=100, workers=1)
    assert len(calls) == 2 and changed.key != first.key
    fresh = reference_for(DEFAULT_MODEL, path, first_tours=8, confirm_tours=100, workers=1, use_cache=False)
    assert len(calls) == 3 and fresh.tours == changed.tours


def test_reference_for_rejects_unknown_settings(tmp_path, cache):
    with pytest.raises(TypeError, match="unknown search settings: tours"):
        reference_for(DEFAULT_MODEL, _write_map(tmp_path / "zig.yaml", ZIGZAG), tours=3)


# ------------------------------------------------------------------------------ CLI


def test_cli_prints_the_table_and_writes_json(tmp_path, cache):
    path = _write_map(tmp_path / "zig.yaml", ZIGZAG)
    out = tmp_path / "ref.json"
    args = ["museum", "best-fixed", "--exhibits", path, "--first-tours", "8", "--confirm-tours", "100", "--quiet"]
    res = run_cli(*args, "--json", str(out))
    assert res.code == 0, res.err
    assert "2-3-1 / " in res.out and "pooled" in res.out and "static" in res.out and "change" in res.out
    assert Reference.from_json(out.read_text()).tours["zig"].best.order == (2, 3, 1)
    assert json.loads(out.read_text())["settings"]["confirm_tours"] == 100
    again = run_cli(*args, "--no-cache")
    assert again.code == 0 and "2-3-1 / " in again.out


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--visitor-model", "nope"], "expected 'module:Class'"),
        (["--visitor-model", "pnpy.museum.visitor:NoSuchModel"], "has no 'NoSuchModel'"),
        (["--exhibits", "missing.yaml"], "cannot read exhibit map"),
        (["--confirm-tours", "1"], "--confirm-tours must be at least 2"),
    ],
)
def test_cli_errors_are_one_line(extra, message, cache):
    res = run_cli("museum", "best-fixed", "--quiet", *extra)
    assert res.code != 0 and message in res.err
    assert len(res.err.strip().splitlines()) == 1 and not res.out


def test_cli_bad_map_is_one_located_line(tmp_path, cache):
    bad = tmp_path / "bad.yaml"
    bad.write_text(
        textwrap.dedent(
            """\
            tours:
              zig:
                intro_words: 10
                exhibits:
                  - {id: 1, name: a, position: [1], words: 1, more_words: 1}
            """
        )
    )
    res = run_cli("museum", "best-fixed", "--quiet", "--exhibits", str(bad))
    assert res.code == 1 and f"{bad}:5:" in res.err and len(res.err.strip().splitlines()) == 1
