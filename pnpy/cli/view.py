"""``pnpy view``: the web viewer on a JSONL log or an episode store (replay), and the piece
``pnpy run --view`` and ``pnpy study --view`` share.

    pnpy view LOG.jsonl|STORE.db [--port P] [--host H] [--plan PLAN]

An episode store (a file named ``.db``, ``.sqlite`` or ``.sqlite3``, or any SQLite file) is
replayed episode by episode, step by step (`pnpy.viewer.episodes`), drawn with ``--plan``'s plans
(default: the museum tours); a missing file, one that is not an episode store, or a store with no
episode is one line naming the file and exit 1.

Serves a local page (http://127.0.0.1:8765/ by default; nothing is fetched from outside) that
replays the log: the plan's drawing with the marking, the running actions, the last events and
the engagement means, with play/pause and a step slider. It serves until Ctrl-C (exit 0). A
missing or garbled log, or a plan that does not load, is one ``file:line: message`` line and exit
1; a port in use is one line and exit 2. Needs the ``view`` extra (aiohttp). See docs/viewer.md.
"""

from __future__ import annotations

import argparse
import errno
import sys
import threading
from pathlib import Path
from typing import Any, TextIO

from pnpy.cli.common import EXIT_ERROR, EXIT_OK, UsageError
from pnpy.viewer import DEFAULT_HOST, DEFAULT_PORT

__all__ = ["cmd_view", "need_aiohttp", "port_number", "register", "start_live_viewer", "start_viewer", "wait_forever"]


def port_number(text: str) -> int:
    """A TCP port, 0 (any free port) to 65535 (ValueError otherwise)."""
    value = int(text)
    if not 0 <= value <= 65535:
        raise ValueError("a port is 0 to 65535")
    return value


def register(subparsers: Any) -> None:
    """Add the ``view`` sub-command to the ``pnpy`` parser."""
    p = subparsers.add_parser(
        "view",
        help="replay a JSONL event log in a local web page",
        description="Serve a local web page replaying LOG (a `pnpy run --log` file): the plan's drawing with its "
        "marking, running actions, last events and engagement, with play/pause and a step slider. "
        "For a live run: pnpy run PLAN ... --view [PORT].",
    )
    p.add_argument("log", metavar="LOG.jsonl|STORE.db", help="a JSONL log, or an episode store (.db, .sqlite)")
    p.add_argument("--port", type=port_number, default=DEFAULT_PORT, metavar="P",
                   help=f"TCP port (default {DEFAULT_PORT}; 0: any free port)")
    p.add_argument("--host", default=DEFAULT_HOST, metavar="H",
                   help="address to bind (default 127.0.0.1: this machine only; the page is read-only)")
    p.add_argument("--plan", metavar="PLAN", help="the plan file to draw (default: the log's run_started source;"
                   " for a store, its episodes' plans: the museum tours)")
    p.set_defaults(func=cmd_view)


def need_aiohttp(what: str) -> None:
    try:
        import aiohttp  # noqa: F401  (only: is it installed?)
    except ImportError:
        raise UsageError(f"{what} needs aiohttp: pip install 'pnpy[view]'") from None


def start_viewer(
    feed: Any, plan: Any, host: str, port: int, option: str = "--port", plans: Any = None, controls: Any = None
) -> Any:
    """Start a `pnpy.viewer.server.ViewerServer` for ``feed`` (the plan drawn when given; ``plans``:
    more plans by name, drawn when the page asks; ``controls``: `pnpy.viewer.control.Controls`
    for ``--control``); a port in use or an address that cannot be bound is a `UsageError`
    naming ``option``."""
    from pnpy.viewer.drawing import plan_info, plan_svg
    from pnpy.viewer.server import ViewerServer

    name = getattr(feed, "plan_of", lambda: (None, None))()[1]
    server = ViewerServer(
        feed, plan_info(plan, name), plan_svg(plan) if plan is not None else None, host, port, plans=plans, controls=controls
    )
    try:
        return server.start()
    except OSError as exc:
        why = "address already in use" if exc.errno == errno.EADDRINUSE else (exc.strerror or str(exc))
        raise UsageError(f"{option} {port}: cannot serve on {host}:{port}: {why}") from None


def start_live_viewer(command: str, port: int, plan: Any, controls: Any = None) -> tuple[Any, Any]:
    """``--view`` of a live run (``pnpy run``, ``pnpy ros run``): the server, started on loopback
    (a `UsageError` without aiohttp or when the port is taken) and announced on stderr as
    ``command``, and the `pnpy.viewer.live.LiveSink` to add to the run's sinks."""
    need_aiohttp("--view")
    from pnpy.viewer.live import LiveFeed, LiveSink

    sink = LiveSink()
    server = start_viewer(LiveFeed(sink), plan, DEFAULT_HOST, port, option="--view", controls=controls)
    print(f"{command}: live viewer at {server.url}", file=sys.stderr, flush=True)
    return server, sink


STORE_SUFFIXES = (".db", ".sqlite", ".sqlite3")
"""A file named so is taken for an episode store (so is any file that starts as SQLite's do)."""


def is_store(path: Path) -> bool:
    """Whether ``path`` names an episode store (by its suffix, or SQLite's header)."""
    if path.suffix.lower() in STORE_SUFFIXES:
        return True
    try:
        with path.open("rb") as f:
            return f.read(16) == b"SQLite format 3\x00"
    except OSError:
        return False


def cmd_view(args: argparse.Namespace) -> int:
    """The ``view`` command (see the module docstring)."""
    need_aiohttp("pnpy view")
    if is_store(Path(args.log)):
        return view_store(args)
    from pnpy.core.diagnostics import PlanError
    from pnpy.formats.loader import load_plan
    from pnpy.viewer.drawing import load_source_plan
    from pnpy.viewer.replay import ReplayFeed, read_log

    feed = ReplayFeed(read_log(args.log))
    plan = None
    if args.plan:
        plan = load_plan(args.plan)
    else:
        source, name = feed.plan_of()
        if source:
            try:
                plan = load_source_plan(source, name, Path(args.log).resolve().parent)
            except PlanError as exc:
                print(f"pnpy view: the log's plan is not drawn: {exc} (give it with --plan)", file=sys.stderr)
    server = start_viewer(feed, plan, args.host, args.port)
    try:
        wait_forever(f"pnpy view: replaying {args.log} ({feed.positions} positions) at {server.url} (Ctrl-C to stop)",
                     sys.stdout)
    finally:
        server.stop()
    return EXIT_OK


def _tour_facts(path: str) -> dict[int, Any]:
    """Per finished episode of the store: what the weekly figures count (`pnpy.report.metrics`)."""
    from pnpy.learning.store import EpisodeStore
    from pnpy.report.metrics import load_tours
    from pnpy.viewer.episodes import TourFacts

    with EpisodeStore(path, read_only=True) as store:
        tours = load_tours(store).tours
    return {
        t.id: TourFacts(t.phase, t.week, t.outcome, t.exhibits_visited, t.n_exhibits,
                        frozenset((s.state, s.action) for s in t.steps))
        for t in tours
    }


def view_store(args: argparse.Namespace) -> int:
    """``pnpy view STORE.db``: replay an episode store's episodes (a bad store: one line, exit 1)."""
    from pnpy.learning.store import EpisodeStore, StoreError
    from pnpy.viewer.episodes import StoredEpisode, StoreReplay

    try:
        with EpisodeStore(args.log, read_only=True) as store:
            steps: dict[int, list[Any]] = {}
            for step in store.steps():
                steps.setdefault(step.episode_id, []).append(step)
            engagement: dict[int, list[Any]] = {}
            for record in store.action_engagement():
                engagement.setdefault(record.episode_id, []).append(record)
            episodes = [
                StoredEpisode(ep.id, ep.plan, ep.policy, ep.started_at, ep.ended_at, ep.outcome, ep.meta,
                              steps.get(ep.id, []), engagement.get(ep.id, []))
                for ep in store.episodes()
            ]
    except StoreError as exc:
        print(exc, file=sys.stderr)
        return EXIT_ERROR
    if not episodes:
        print(f"{args.log}: the episode store has no episode", file=sys.stderr)
        return EXIT_ERROR
    plans = _store_plans(args.plan)
    feed = StoreReplay(episodes, plans, _tour_facts(args.log))
    first = plans.get(episodes[0].plan)
    server = start_viewer(feed, first, args.host, args.port, plans=plans)
    try:
        wait_forever(f"pnpy view: replaying {args.log} ({len(episodes)} episodes, {feed.positions} positions) at"
                     f" {server.url} (Ctrl-C to stop)", sys.stdout)
    finally:
        server.stop()
    return EXIT_OK


def _store_plans(plan: str | None) -> dict[str, Any]:
    """The plans a store's episodes are drawn with: ``--plan`` (a file; a template's instances), else
    the museum tours; none (a note on stderr) when they do not load."""
    from pnpy.core.diagnostics import PlanError
    from pnpy.learning.mdp import load_deployment
    from pnpy.museum.study import default_plan

    source = plan or (str(default_plan()) if default_plan().exists() else None)
    if source is None:
        return {}
    try:
        return dict(load_deployment([source]).plans)
    except (PlanError, ValueError) as exc:
        print(f"pnpy view: the episodes are not drawn: {exc} (give their plan with --plan)", file=sys.stderr)
        return {}


def wait_forever(notice: str | None = None, stream: TextIO | None = None) -> None:
    """Print ``notice`` on ``stream`` (default stderr), then block until Ctrl-C (returns then,
    instead of raising): a Ctrl-C sent as soon as the notice is read is caught too."""
    try:
        if notice:
            print(notice, file=stream or sys.stderr, flush=True)
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
