"""``pnpy ros``: run plans on a ROS 2 robot, and check ROS bindings files.

    pnpy ros run PLAN --bindings FILE [--plan-folder DIR] [--rate HZ] [--store FILE.sqlite]
                 [--policy static|ucbvi|greedy|random] [--settings FILE] [--seed N] [--serve]
                 [--max-seconds S]
                 [--log FILE.jsonl] [-q] [--name NODE] [--view [PORT]] [--ros-args ...]
    pnpy ros check FILE [PLAN ...]

``run`` starts the pnpy node (`pnpy.ros.node`) with PLAN and exits when it ends: 0 on a goal,
3 on a fail or a ``--max-seconds`` stop, 1 when the plan or the bindings are wrong (one
``file:line:col: message`` line, before ROS is started), 2 on bad usage, 130 on Ctrl-C (goals
are cancelled first). With ``--serve`` the node stays up after the plan and takes start requests
(PLAN may then be ``-``: start nothing). ``check`` loads the bindings (importing every interface
type, resolving every field) and binds the plans to them, without starting ROS.

``--view`` serves the live web viewer (docs/viewer.md) on 127.0.0.1:PORT (default 8765) while
the node runs: one `pnpy.viewer.live.LiveSink` is among every run's sinks (it follows each new
run), so the node's executor thread only appends to bounded deques and never waits on the page.
Without ``--serve`` the page keeps showing the run's end until Ctrl-C.

This module imports no ROS at import time, so ``pnpy`` works where rclpy is missing.
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any

from pnpy.cli.common import EXIT_INTERRUPTED, UsageError
from pnpy.cli.view import port_number
from pnpy.settings import POLICIES
from pnpy.viewer import DEFAULT_PORT

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add ``ros run`` and ``ros check`` to the ``pnpy`` parser."""
    ros = subparsers.add_parser(
        "ros", help="run plans on a ROS 2 robot (the pnpy node)", description=__doc__.split("\n\n")[0]
    )
    verbs = ros.add_subparsers(dest="ros_command", metavar="VERB")

    p = verbs.add_parser(
        "run",
        help="run a plan as a ROS 2 node",
        description="Run PLAN on ROS 2 with the actions, conditions and engagement the bindings file binds. "
        "Exit 0 on a goal, 3 on a fail, 1 on a plan or bindings error, 130 on Ctrl-C.",
    )
    p.add_argument(
        "plan", metavar="PLAN", help="plan file, FILE#instance, a plan name in --plan-folder, or - (none, with --serve)"
    )
    p.add_argument(
        "--bindings",
        "--actions",
        dest="bindings",
        required=True,
        metavar="FILE",
        help="bindings file with a ros: section",
    )
    p.add_argument("--plan-folder", metavar="DIR", help="where start requests look for plans (default: PLAN's folder)")
    p.add_argument("--rate", type=float, default=10.0, metavar="HZ", help="plan steps per second (default 10)")
    p.add_argument(
        "--store", metavar="FILE.sqlite", help="record runs in this episode store (and rebuild the learner from it)"
    )
    p.add_argument(
        "--policy",
        choices=POLICIES,
        help="choice policy (default: the settings file's, else static)",
    )
    p.add_argument("--settings", metavar="FILE.yaml", help="settings file: policy, sigma, optimistic, seed")
    p.add_argument("--seed", type=int, help="learner's random seed (default: the settings file's, else 0)")
    p.add_argument("--serve", action="store_true", help="keep the node up after the plan, for start requests")
    p.add_argument(
        "--max-seconds", type=float, default=0.0, metavar="S", help="stop a run after S seconds (outcome time-limit)"
    )
    p.add_argument("--strict", action="store_true", help="upstream goal/fail rule")
    p.add_argument("--log", metavar="FILE.jsonl", help="also write every event as JSON lines")
    p.add_argument("-q", "--quiet", action="store_true", help="print only the result line")
    p.add_argument("--name", default="pnpy", help="node name (default pnpy)")
    p.add_argument("--view", nargs="?", const=DEFAULT_PORT, type=port_number, metavar="PORT",
                   help=f"serve the live web viewer on 127.0.0.1:PORT (default {DEFAULT_PORT}; 0: any free port)")
    p.add_argument("--control", action="store_true",
                   help="with --view: the page gets start, stop and policy buttons (the node's own requests)")
    p.add_argument("--log-level", default="WARNING", help="Python logging level (default WARNING)")
    p.add_argument(
        "--ros-args",
        nargs=argparse.REMAINDER,
        default=[],
        dest="ros_args",
        help="ROS arguments (remaps, parameters), to the end",
    )
    p.set_defaults(func=cmd_run)

    c = verbs.add_parser("check", help="check a ROS bindings file (and bind plans to it) without starting ROS")
    c.add_argument("bindings", metavar="FILE")
    c.add_argument("plans", nargs="*", metavar="PLAN")
    c.set_defaults(func=cmd_check)
    ros.set_defaults(func=lambda args: (ros.print_help(), 2)[1])


def _usage(message: str) -> Exception:
    return UsageError(message)


def _need_rclpy() -> None:
    try:
        import rclpy  # noqa: F401
    except ImportError as exc:
        raise _usage(
            f"rclpy is not importable ({exc}): install the ros extra (pip install 'pnpy[ros]') or source a ROS 2 installation"
        ) from None


def cmd_run(args: argparse.Namespace) -> int:
    """``pnpy ros run`` (see the module docstring)."""
    level = getattr(logging, str(args.log_level).upper(), None)
    if not isinstance(level, int):
        raise _usage(f"--log-level {args.log_level!r} is not a logging level")
    logging.basicConfig(level=level, stream=sys.stderr, format="%(levelname)s %(name)s: %(message)s")
    if not args.rate > 0:
        raise _usage(f"--rate must be > 0, got {args.rate}")
    if args.max_seconds < 0:
        raise _usage(f"--max-seconds must be >= 0, got {args.max_seconds}")
    if args.plan == "-" and not args.serve:
        raise _usage("PLAN - (no plan) needs --serve")
    _need_rclpy()
    from pnpy.ros.node import NodeOptions, OptionError, prepare, serve

    options = NodeOptions(
        bindings=args.bindings,
        plan="" if args.plan == "-" else args.plan,
        plan_folder=args.plan_folder or "",
        rate=args.rate,
        store=args.store or "",
        policy=args.policy or "",
        settings=args.settings or "",
        seed=-1 if args.seed is None else args.seed,
        max_seconds=args.max_seconds,
        strict=args.strict,
        exit_on_end=not args.serve,
    )
    if args.control and args.view is None:
        raise _usage("--control needs --view (it adds buttons to the viewer's page)")
    try:
        prepared = prepare(options)  # every plan and binding error before ROS starts
    except OptionError as exc:
        raise _usage(str(exc)) from None
    log_stream = None
    if args.log:
        try:
            log_stream = open(args.log, "a", encoding="utf-8")
        except OSError as exc:
            prepared.close()
            raise _usage(f"--log {args.log}: {exc.strerror}") from None
    outcomes: list[Any] = []
    viewer, live, controls = None, None, None
    if args.view is not None:
        if args.control:
            from pnpy.ros.learning import POLICIES
            from pnpy.viewer.control import NodeControls

            controls = NodeControls(prepared.policy, tuple(POLICIES))
        try:
            from pnpy.cli.view import start_live_viewer

            viewer, live = start_live_viewer("pnpy ros run", args.view, prepared.first, controls)
        except UsageError:
            prepared.close()
            if log_stream is not None:
                log_stream.close()
            raise

    def sinks() -> list[Any]:
        from pnpy.runtime.monitors.console import ConsoleMonitor
        from pnpy.runtime.monitors.jsonl import JsonlLog

        out: list[Any] = [_Outcomes(outcomes)]
        if not args.quiet:
            out.append(ConsoleMonitor(sys.stdout))
        if log_stream is not None:
            out.append(JsonlLog(log_stream, flush_every=1))
        if live is not None:
            out.append(live)  # one sink for every run: the page follows the latest
        return out

    try:
        on_node = None if controls is None else (lambda pnode: controls.attach(pnode.supervisor.stop, pnode.supervisor.start))
        code = serve(options, args.ros_args, prepared, sinks, node_name=args.name, on_node=on_node)
        if viewer is not None and code != EXIT_INTERRUPTED:
            from pnpy.cli.view import wait_forever

            wait_forever(f"pnpy ros run: the node ended; the viewer shows its end at {viewer.url} until Ctrl-C")
    finally:
        if log_stream is not None:
            log_stream.close()
        if viewer is not None:
            viewer.stop()
    if outcomes and not args.serve:
        ev = outcomes[-1]
        took = f"step {ev.step}"
        if code == 130:
            print(f"interrupted ({took}): running actions were interrupted, their goals cancelled", file=sys.stderr)
        elif ev.result == "goal":
            print(f"goal reached: {ev.outcome} ({took})")
        else:
            print(f"plan failed: outcome {ev.outcome} ({took})")
    return code


class _Outcomes:
    """Sink keeping each run's `RunEnded`, for the result line."""

    def __init__(self, out: list[Any]) -> None:
        self.out = out

    def on_event(self, ev: object) -> None:
        from pnpy.runtime.monitors.events import RunEnded

        if isinstance(ev, RunEnded):
            self.out.append(ev)


def cmd_check(args: argparse.Namespace) -> int:
    """``pnpy ros check``: load the bindings and bind each plan, printing ``ok`` lines."""
    from pnpy.formats.loader import load_plans
    from pnpy.ros.bindings import load_ros_bindings
    from pnpy.ros.supervisor import check_binding

    rb = load_ros_bindings(args.bindings)
    ros = rb.ros
    print(
        f"{rb.source}: ok ({len(rb.bindings.entries)} action bindings, {len(ros.actions)} of them ROS;"
        f" {len(ros.conditions)} topic conditions; events {ros.events.topic or 'off'};"
        f" engagement {ros.engagement.topic or 'off'})"
    )
    for spec in args.plans:
        path, _, instance = spec.partition("#")
        plans = [p for p in load_plans(path) if not instance or p.name == instance]
        if not plans:
            raise _usage(f"{path} has no plan {instance!r}")
        for plan in plans:
            check_binding(plan, rb)
            print(f"{path}#{plan.name}: ok")
    return 0
