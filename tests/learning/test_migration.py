"""Plans change, the store stays: stored steps read by meaning under a changed tour."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from pnpy.cli import main as cli_main
from pnpy.learning.mdp import load_deployment
from pnpy.learning.migration import StepMapping, bit_names, migration_summary, recorded_layouts
from pnpy.learning.session import LearningSession, state_from_key
from pnpy.learning.store import EpisodeStore
from pnpy.museum.exhibits import load_exhibits
from pnpy.museum.sim import TourSimulator
from pnpy.museum.visitor import visitor_model_for_map
from tests.helpers import ROOT

MUSEUM = ROOT / "plans" / "museum"
NEW_EXHIBIT = "      - {id: 6, name: Ivory chess piece, position: [28.0, 10.0], words: 120, more_words: 100, appeal: 0.7}\n"


def changed_museum(folder: Path) -> Path:
    """A copy of the museum plans whose art tour lost exhibit 3 and gained exhibit 6."""
    shutil.copytree(MUSEUM, folder)
    data = folder / "exhibits.data.yaml"
    lines = data.read_text().splitlines(keepends=True)
    start = next(i for i, line in enumerate(lines) if line.startswith("  art:"))
    gone = next(i for i in range(start, len(lines)) if "{id: 3," in lines[i])
    last = next(i for i in range(gone, len(lines)) if "{id: 5," in lines[i])
    lines[last + 1 : last + 1] = [NEW_EXHIBIT]
    del lines[gone]
    data.write_text("".join(lines))
    return folder / "tour.yaml"


def write_store(path: Path, plans: Path, tours: int, seed: int = 0) -> None:
    """`tours` static tours of every plan, simulated and stored."""
    dep = load_deployment([str(plans)])
    exhibits = load_exhibits(plans.parent / "exhibits.data.yaml")
    model = visitor_model_for_map(exhibits=str(plans.parent / "exhibits.data.yaml"))
    with EpisodeStore(path) as store:
        session = LearningSession(dep, policy="static", store=store, seed=seed)
        session.learn = False
        sim = TourSimulator(session, exhibits, model, seed=seed, store=store)
        for i in range(tours):
            sim.run_tour(dep.plan_names[i % len(dep.plan_names)], 600.0 * i)


@pytest.fixture(scope="module")
def old_store(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("old") / "episodes.db"
    write_store(path, MUSEUM / "tour.yaml", 80)
    return path


@pytest.fixture(scope="module")
def new_plans(tmp_path_factory) -> Path:
    return changed_museum(tmp_path_factory.mktemp("new") / "museum")


def _shown(names, flags) -> set[str]:
    return {n for n, f in zip(names, flags) if f}


def test_the_store_records_what_each_flag_means(old_store: Path) -> None:
    dep = load_deployment([str(MUSEUM / "tour.yaml")])
    with EpisodeStore(old_store, read_only=True) as store:
        layouts = recorded_layouts(store)
    assert sorted(layouts) == sorted(dep.plan_names)
    for plan, entries in layouts.items():
        assert entries == [(entries[0][0], bit_names(dep, plan))]
    assert bit_names(dep, "art")[:6] == (
        "place:gotoExhibit_1_done", "place:gotoExhibit_2_done", "place:gotoExhibit_3_done",
        "place:gotoExhibit_4_done", "place:gotoExhibit_5_done", None,
    )


def test_steps_are_mapped_by_meaning_onto_the_changed_tour(old_store: Path, new_plans: Path) -> None:
    old, new = load_deployment([str(MUSEUM / "tour.yaml")]), load_deployment([str(new_plans)])
    old_names, new_names = bit_names(old, "art"), bit_names(new, "art")
    assert new_names[2] == "place:gotoExhibit_4_done"  # exhibit 4's flag moved down one place
    with EpisodeStore(old_store, read_only=True) as store:
        mapping = StepMapping.for_store(new, store)
        steps = list(store.steps())
        art = {e.id for e in store.episodes(plan="art")}
    kept_art = 0
    for step in steps:
        mapped = mapping.map(step.episode_id, step.state, step.action, step.next_state)
        before = state_from_key(step.state)
        if step.episode_id not in art:
            assert mapped is not None and mapped[0] == before  # the other tours did not change
            continue
        shown = _shown(old_names, before.flags) | _shown(old_names, state_from_key(step.next_state).flags)
        if "place:gotoExhibit_3_done" in shown or step.action == "gotoExhibit_3":
            assert mapped is None  # after the removed exhibit: not a tour the new plan can be in
            continue
        assert mapped is not None
        kept_art += 1
        assert _shown(new_names, mapped[0].flags) == _shown(old_names, before.flags)
        assert new.action_id[step.action] in new.admissible(mapped[0])
    rep = mapping.report
    assert kept_art > 0 and rep.remapped > 0
    assert rep.kept + sum(rep.dropped.values()) == len(steps)
    assert rep.describe().startswith(f"kept {rep.kept:,} of {len(steps):,} stored steps ({rep.remapped:,} with")
    assert f"feature gone {rep.dropped['feature gone']:,}" in rep.describe()
    assert set(rep.dropped) <= {"feature gone", "action gone", "not admissible"} and rep.dropped["feature gone"] > 0


def test_warm_start_keeps_the_data_and_the_new_exhibit_starts_unexplored(old_store: Path, new_plans: Path) -> None:
    new = load_deployment([str(new_plans)])
    with EpisodeStore(old_store, read_only=True) as store:
        session = LearningSession(new, policy="ucbvi")
        used = session.warm_start_from_store(store)
        summary = migration_summary(new, store)
    assert session.migration is not None and used == session.migration.kept == summary["steps"]["kept"]
    assert summary["new_features"] == {plan: (["gotoExhibit_6_done"] if plan == "art" else []) for plan in new.plan_names}
    never = summary["never_tried"]
    # The static tours showed art's exhibits 1, 2, then the removed 3: 4 and 5 come after it,
    # and 6 is new; the other tours keep all they had.
    assert "gotoExhibit_6" in never["art"] and "gotoExhibit_1" not in never["art"]
    assert all("gotoExhibit_1" not in options for options in never.values())
    # After describeTour in art, what was shown first keeps its data, and the optimistic learner
    # tries an option without any (the new exhibit among them).
    start = next(s for s in map(state_from_key, _keys(old_store, "art")) if s.previous == "describeTour")
    s = new.encode(start)
    assert session.agent.count(s, new.action_id["gotoExhibit_1"]) > 0
    assert session.agent.count(s, new.action_id["gotoExhibit_6"]) == 0.0
    assert session.agent.count(s, session.agent.act(1, s, new.admissible(start))) == 0.0


def _keys(path: Path, plan: str) -> list[str]:
    with EpisodeStore(path, read_only=True) as store:
        art = {e.id for e in store.episodes(plan=plan)}
        return [s.state for s in store.steps() if s.episode_id in art]


def test_pnpy_learn_migrate_reports_kept_dropped_and_never_tried(old_store: Path, new_plans: Path, capsys) -> None:
    assert cli_main(["learn", "migrate", str(old_store), "--plans", str(new_plans)]) == 0
    out = capsys.readouterr().out
    assert "kept" in out and "feature gone" in out
    assert "art: new since the store was written: gotoExhibit_6_done" in out
    art = next(line for line in out.splitlines() if line.startswith("  art: never tried"))
    assert "gotoExhibit_6" in art and "gotoExhibit_1" not in art


def test_pnpy_learn_migrate_names_a_bad_plan_in_one_line(old_store: Path, tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("plan: x\nsteps: [\n")
    assert cli_main(["learn", "migrate", str(old_store), "--plans", str(bad)]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(bad) in err[0]
