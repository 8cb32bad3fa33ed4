"""``pnpy run``: run a plan with bound actions, on a wall or virtual clock.

    pnpy run PLAN --actions BINDINGS [--rate HZ] [--virtual-clock] [--log FILE.jsonl]
             [--max-seconds S] [--store FILE.sqlite] [--quiet] [--transitions] [--view [PORT]]

``--view`` serves the live web viewer (docs/viewer.md) on 127.0.0.1:PORT (default 8765) while
the plan runs; after the run the page keeps showing its end until Ctrl-C, and the exit status is
the run's.

Exit status: 0 the plan reached a goal; 3 it ended in a fail place, an action failed and the
plan does not handle it (outcome ``failed``), or it was stopped by ``--max-seconds`` or a
deadlock (the outcome is printed); 1 the plan or the bindings are wrong
(one ``file:line:col: message`` line); 2 bad usage; 130 Ctrl-C (running actions are interrupted,
the log and the store are written first).
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from pnpy.cli.common import EXIT_INTERRUPTED, EXIT_OK, EXIT_PLAN_FAILED, UsageError
from pnpy.cli.view import port_number
from pnpy.settings import POLICIES
from pnpy.viewer import DEFAULT_PORT

__all__ = ["cmd_run", "register"]

VIRTUAL_DEFAULT_MAX_SECONDS = 3600.0


def register(subparsers: Any) -> None:
    """Add the ``run`` sub-command to the ``pnpy`` parser."""
    p = subparsers.add_parser(
        "run",
        help="run a plan with bound actions (wall or virtual clock)",
        description="Run PLAN with the action implementations BINDINGS names. Exit 0 on a goal, "
        "3 on a fail outcome, 1 on a plan or bindings error, 130 on Ctrl-C.",
    )
    p.add_argument("plan", metavar="PLAN")
    p.add_argument(
        "--actions", required=True, metavar="BINDINGS", help="bindings file (YAML): action name or glob -> implementation"
    )
    p.add_argument(
        "--rate", type=float, default=10.0, metavar="HZ", help="steps per second (default 10); the virtual clock's dt is 1/HZ"
    )
    p.add_argument("--virtual-clock", action="store_true", help="simulated time: no waiting, reproducible")
    p.add_argument("--log", metavar="FILE.jsonl", help="write every event as JSON lines")
    p.add_argument(
        "--max-seconds",
        type=float,
        metavar="S",
        help="stop after S clock seconds (outcome time-limit); default: none,"
        f" {VIRTUAL_DEFAULT_MAX_SECONDS:.0f} with --virtual-clock",
    )
    p.add_argument("--store", metavar="FILE.sqlite", help="record the run as an episode of this episode store")
    p.add_argument("--strict", action="store_true", help="upstream goal/fail rule (all goal places exactly marked)")
    p.add_argument("--policy", choices=POLICIES,
                   help="choice policy (default static; ucbvi/greedy rebuild the model from --store)")
    p.add_argument("--settings", metavar="FILE.yaml", help="settings file: policy, sigma, optimistic, seed")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the result line")
    p.add_argument("--transitions", action="store_true", help="also print every transition fired")
    p.add_argument("--view", nargs="?", const=DEFAULT_PORT, type=port_number, metavar="PORT",
                   help=f"serve the live web viewer on 127.0.0.1:PORT (default {DEFAULT_PORT}; 0: any free port)"
                   " until Ctrl-C after the run")
    p.add_argument("--control", action="store_true",
                   help="with --view: the page gets a stop button (the viewer is read-only without it)")
    p.add_argument("--log-level", default="WARNING", help="Python logging level for actions and conditions (default WARNING)")
    p.set_defaults(func=cmd_run)


def _usage(message: str) -> Exception:
    return UsageError(message)


def cmd_run(args: argparse.Namespace) -> int:
    """The ``run`` command (see the module docstring)."""
    from pnpy.core.clock import VirtualClock, WallClock
    from pnpy.formats.loader import load_plan
    from pnpy.runtime.actions.adapter import bind
    from pnpy.runtime.actions.bindings import load_bindings
    from pnpy.runtime.knowledge.kb import KnowledgeBase
    from pnpy.runtime.monitors.console import ConsoleMonitor
    from pnpy.runtime.monitors.recorder import EpisodeRecorder
    from pnpy.runtime.monitors.tracelog import TraceLog
    from pnpy.runtime.runner import Runner

    if not args.rate > 0:
        raise _usage(f"--rate must be > 0, got {args.rate}")
    if args.max_seconds is not None and not args.max_seconds > 0:
        raise _usage(f"--max-seconds must be > 0, got {args.max_seconds}")
    if args.control and args.view is None:
        raise _usage("--control needs --view (it adds buttons to the viewer's page)")
    level = getattr(logging, str(args.log_level).upper(), None)
    if not isinstance(level, int):
        raise _usage(f"--log-level {args.log_level!r} is not a logging level")
    logging.basicConfig(level=level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")

    plan = load_plan(args.plan)
    bindings = load_bindings(args.actions)
    clock = VirtualClock(dt=1.0 / args.rate) if args.virtual_clock else WallClock(rate=args.rate)
    cfg = bindings.conditions
    kb = KnowledgeBase(clock, closed_world=cfg.closed_world, fluents=dict(cfg.fluents))
    factory = bind(plan, bindings, clock, kb)  # every binding error before anything runs
    max_seconds = args.max_seconds
    if max_seconds is None and args.virtual_clock:
        max_seconds = VIRTUAL_DEFAULT_MAX_SECONDS

    sinks: list[Any] = []
    if not args.quiet:
        sinks.append(ConsoleMonitor(sys.stdout, transitions=args.transitions))
    if args.log:
        try:
            sinks.append(TraceLog(args.log))  # the JSONL log, formatted by a writer process
        except OSError as exc:
            raise _usage(f"--log {args.log}: {exc.strerror}") from None
    store = None
    if args.store:
        from pnpy.learning.store import EpisodeStore, StoreError

        try:
            store = EpisodeStore(args.store)
        except StoreError as exc:
            for s in sinks:
                _close(s)
            raise _usage(f"--store: {exc}") from None
        sinks.append(EpisodeRecorder(store))

    viewer = None
    controls = None
    if args.view is not None:
        if args.control:
            from pnpy.viewer.control import RunControls

            controls = RunControls()
        viewer = _start_viewer(args.view, plan, sinks, store, controls)
    meta = {"clock": "virtual" if args.virtual_clock else "wall", "rate": args.rate}
    runner = Runner(plan, factory, clock, sinks, kb, strict=args.strict, meta=meta)
    if controls is not None:
        controls.attach(runner)
    try:
        session = _learning_session(args, plan, store, sinks, runner)
        try:
            result = runner.run(max_seconds=max_seconds, handle_sigint=True)
        finally:
            if session is not None:
                session.end_episode(clock.now())
            runner.monitors.close()
            if store is not None:
                store.close()
        code = _report(result)
        if viewer is not None and not result.interrupted:
            from pnpy.cli.view import wait_forever

            wait_forever(f"pnpy run: the run ended; the viewer shows its end at {viewer.url} until Ctrl-C")
        return code
    finally:
        if viewer is not None:
            viewer.stop()


def _report(result: Any) -> int:
    """Print how the run ended; its exit status."""
    took = f"step {result.steps}, {result.duration:.2f} s"
    if result.interrupted:
        print(f"interrupted ({took}): running actions were interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    if result.reached_goal:
        print(f"goal reached: {result.outcome} ({took})", flush=True)
        return EXIT_OK
    why = ""
    if result.failure is not None:
        action, reason = result.failure
        why = f": {action} failed" + (f" ({reason})" if reason else "") + " and the plan does not handle it"
    print(f"plan failed: outcome {result.outcome}{why} ({took})", flush=True)
    return EXIT_PLAN_FAILED


def _start_viewer(port: int, plan: Any, sinks: list[Any], store: Any, controls: Any = None) -> Any:
    """The live viewer's sink (added to ``sinks``) and its server, started (port errors first)."""
    from pnpy.cli.view import start_live_viewer

    try:
        server, sink = start_live_viewer("pnpy run", port, plan, controls)
    except UsageError:
        for s in sinks:
            _close(s)
        if store is not None:
            store.close()
        raise
    sinks.append(sink)
    return server


def _learning_session(args: argparse.Namespace, plan: Any, store: Any, sinks: list[Any], runner: Any) -> Any:
    """A learning session for the run when a policy other than the plain static one is asked
    for (or the run is recorded in a store, so its steps can be learned from later)."""
    from pnpy.settings import load_settings

    settings = load_settings(args.settings)
    policy = args.policy or settings.policy
    if not plan.choice_points:
        if policy != "static":
            raise _usage(f"--policy {policy}: the plan declares no choice points")
        return None
    if policy == "static" and store is None:
        return None  # the executor's own policy is the static one (pnpy.core.choice_defaults)
    if policy in ("ucbvi", "greedy") and store is None:
        raise _usage(f"--policy {policy} needs --store: the learned model is rebuilt from its episodes")
    from pnpy.learning.mdp import Deployment
    from pnpy.learning.session import LearningSession
    from pnpy.runtime.monitors.engagement import EngagementMonitor
    from pnpy.runtime.monitors.recorder import EpisodeRecorder

    learner = settings.learner()
    session = LearningSession(
        Deployment([plan], **learner.deployment_options()), policy=policy, seed=settings.seed, store=store, learner=learner
    )
    if store is not None:
        session.warm_start_from_store(store)
        if session.migration is not None and session.migration.changed:
            print(f"pnpy run: the plans changed since the store was written: {session.migration.describe()}", file=sys.stderr)
    recorder = next((s for s in sinks if isinstance(s, EpisodeRecorder)), None)
    monitor = next((s for s in sinks if isinstance(s, EngagementMonitor)), None)
    if args.view is not None:
        from pnpy.viewer.live import LiveSink

        for viewer in (s for s in sinks if isinstance(s, LiveSink)):  # the page's choice panel
            session.choice_listeners.append(viewer.choices.append)
    if monitor is not None:
        from pnpy.learning.session import MonitorRecords

        session.engagement = MonitorRecords(monitor)
    session.begin_episode(
        runner.executor,
        runner.clock.now(),
        clock=runner.clock.now,
        owner=recorder,
    )
    return session


def _close(sink: Any) -> None:
    closer = getattr(sink, "close", None)
    if callable(closer):
        closer()
