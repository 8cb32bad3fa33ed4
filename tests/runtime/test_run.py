"""The run loop, the clocks and `pnpy run` (in-process and as a real subprocess, Ctrl-C included)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading

import pytest

from pnpy.cli import main
from pnpy.core.clock import VirtualClock, WallClock
from pnpy.formats.loader import load_plan
from pnpy.learning.store import EpisodeStore
from pnpy.runtime.actions import Action, Bindings
from pnpy.runtime.monitors import read_jsonl
from pnpy.runtime.runner import Runner, run_plan
from tests.helpers import FIXTURES as FIXTURE_ROOT
from tests.helpers import ROOT

REPO = ROOT
FIXTURES = FIXTURE_ROOT / "run"
PNPY = REPO / ".venv" / "bin" / "pnpy"
TOUR = str(FIXTURES / "tour.pnml")
BINDINGS = str(FIXTURES / "tour_bindings.yaml")

FAULTS = '''
from pnpy.runtime.actions import Action

class Refuses(Action):
    def on_step(self):
        self.fail("battery low")
'''

DEAD_PNML = """<pnml><net id="dead">
  <place id="init"><name><value>init</value></name><initialMarking><value>1</value></initialMarking></place>
  <place id="stuck"><name><value>stuck</value></name></place>
  <place id="ok"><name><value>goal</value></name></place>
  <transition id="t1"><name><value>T1</value></name></transition>
  <arc id="a1" source="init" target="t1"/><arc id="a2" source="t1" target="stuck"/>
</net></pnml>
"""


class Quick(Action):
    def on_step(self) -> None:
        self.succeed()


# -- clocks ------------------------------------------------------------------------------------------


def test_virtual_clock():
    clock = VirtualClock(dt=0.5, start=100.0)
    assert clock.now() == 100.0 and clock.period == 0.5
    for _ in range(4):
        clock.tick()
    clock.advance(1.0)
    assert clock.now() == pytest.approx(103.0)
    with pytest.raises(ValueError):
        clock.advance(-1)
    with pytest.raises(ValueError):
        VirtualClock(dt=0)


def test_wall_clock_is_monotonic_and_wake_cuts_a_tick_short():
    clock = WallClock(rate=0.01)  # a 100 s period
    a = clock.now()
    done = threading.Event()
    t = threading.Thread(target=lambda: (clock.tick(), done.set()), daemon=True)
    t.start()
    clock.wake()
    assert done.wait(10), "wake() did not end the tick"
    assert clock.now() >= a
    with pytest.raises(ValueError):
        WallClock(rate=0)


def test_a_short_run_on_the_wall_clock():
    result = run_plan(load_plan(FIXTURES / "one_action.pnml"), Bindings.of({"act": Quick}), WallClock(rate=200), max_seconds=30)
    assert result.outcome == "goal" and result.duration > 0


# -- how runs end -------------------------------------------------------------------------------------


def test_stop_reasons(tmp_path):
    tour = load_plan(FIXTURES / "tour.pnml")
    from pnpy.runtime.actions import load_bindings

    b = load_bindings(BINDINGS)
    result = run_plan(tour, b, VirtualClock(dt=0.1))
    assert (result.result, result.outcome, result.stopped, result.steps) == ("goal", "goal", None, 67)
    assert result.reached_goal and result.duration == pytest.approx(6.6)
    result = run_plan(tour, b, VirtualClock(dt=0.1), max_seconds=1.0)
    assert (result.result, result.outcome, result.stopped) == ("fail", "time-limit", "time-limit")
    result = run_plan(tour, b, VirtualClock(dt=0.1), max_steps=3)
    assert (result.outcome, result.steps) == ("step-limit", 3)
    dead = tmp_path / "dead.pnml"
    dead.write_text(DEAD_PNML)
    result = run_plan(load_plan(dead), Bindings(), VirtualClock())
    assert (result.outcome, result.stopped, result.steps) == ("deadlock", "deadlock", 1)


def test_request_stop_interrupts_and_then_ends_running_actions():
    log: list[str] = []

    class StopsTheRun(Action):
        runner: Runner | None = None

        def on_step(self) -> None:
            if self.elapsed >= 1.0 and StopsTheRun.runner is not None:
                StopsTheRun.runner.request_stop()  # e.g. an operator's stop button

        def on_interrupt(self) -> None:
            log.append("interrupt")

        def on_stop(self, reason: str) -> None:
            log.append(f"stop:{reason}")

    runner = Runner(load_plan(FIXTURES / "one_action.pnml"), Bindings.of({"act": StopsTheRun}), VirtualClock(dt=0.1))
    StopsTheRun.runner = runner
    result = runner.run(max_seconds=60)
    assert (result.result, result.outcome, result.stopped, result.interrupted) == ("fail", "stopped", "stopped", False)
    assert log == ["interrupt", "stop:stopped"]


# -- pnpy run, in process ---------------------------------------------------------------------------------


def test_cli_run_goal(capsys, tmp_path):
    log = tmp_path / "run.jsonl"
    rc = main(["run", TOUR, "--actions", BINDINGS, "--virtual-clock", "--log", str(log)])
    out = capsys.readouterr().out
    assert rc == 0
    assert "start say_hello" in out and out.rstrip().endswith("goal reached: goal (step 67, 6.60 s)")
    events = read_jsonl(log)
    assert events[0]["event"] == "run_started" and events[-1]["outcome"] == "goal"


def test_cli_run_fail_outcome_exits_3(capsys, tmp_path):
    (tmp_path / "actions").mkdir()
    (tmp_path / "actions" / "faults.py").write_text(FAULTS)
    b = tmp_path / "b.yaml"
    b.write_text("actions:\n  act: faults.refuses\n")
    rc = main(["run", str(FIXTURES / "one_action.pnml"), "--actions", str(b), "--virtual-clock", "-q"])
    out = capsys.readouterr().out
    assert rc == 3
    assert out.strip() == "plan failed: outcome fail (step 2, 0.10 s)"


def test_cli_run_time_limit_exits_3(capsys):
    rc = main(["run", TOUR, "--actions", BINDINGS, "--virtual-clock", "--max-seconds", "1", "-q"])
    assert rc == 3 and "outcome time-limit" in capsys.readouterr().out


def test_cli_bindings_error_is_one_located_line(capsys, tmp_path):
    b = tmp_path / "b.yaml"
    b.write_text("actions:\n  goto_*:\n    impl: demo.goto\n    params: {speed: fast}\n")
    rc = main(["run", TOUR, "--actions", str(b), "--virtual-clock"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 1
    assert len(err) == 1 and err[0].endswith(":4:21: action goto_A (demo.goto): parameter 'speed': expected float, got 'fast'")
    assert "Traceback" not in err[0]
    rc = main(["run", str(tmp_path / "missing.pnml"), "--actions", BINDINGS])
    assert rc == 1 and "no such plan file" in capsys.readouterr().err


def test_cli_usage_errors_exit_2(capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", TOUR])  # no --actions
    assert info.value.code == 2
    assert main(["run", TOUR, "--actions", BINDINGS, "--rate", "0"]) == 2
    assert "--rate must be > 0" in capsys.readouterr().err


# -- pnpy run, as a real process ----------------------------------------------------------------------------


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


@pytest.mark.skipif(not PNPY.exists(), reason="console script not installed (pip install -e .)")
def test_subprocess_run_goal(tmp_path):
    store = tmp_path / "s.sqlite"
    proc = subprocess.run(
        [str(PNPY), "run", TOUR, "--actions", BINDINGS, "--virtual-clock", "--store", str(store)],
        cwd=REPO, capture_output=True, text=True, timeout=60, env=_env(),
    )
    assert proc.returncode == 0, proc.stderr
    assert "goal reached: goal" in proc.stdout
    with EpisodeStore(store, read_only=True) as s:
        assert [e.outcome for e in s.episodes()] == ["goal"]


@pytest.mark.skipif(not PNPY.exists(), reason="console script not installed (pip install -e .)")
@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_ctrl_c_interrupts_running_actions_records_and_exits_130(tmp_path):
    log = tmp_path / "run.jsonl"
    store = tmp_path / "s.sqlite"
    proc = subprocess.Popen(
        [str(PNPY), "run", str(FIXTURES / "long_wait.pnml"), "--actions", BINDINGS, "--rate", "20",
         "--log", str(log), "--store", str(store)],
        cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=_env(),
    )
    killer = threading.Timer(60, proc.kill)  # never hang the test suite
    killer.start()
    try:
        assert proc.stdout is not None
        seen: list[str] = []
        for line in proc.stdout:
            seen.append(line)
            if "start wait_600" in line:
                break
        assert any("start wait_600" in s for s in seen), seen
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        killer.cancel()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert "interrupt wait_600" in out
    events = read_jsonl(log)
    names = [e["event"] for e in events]
    assert "action_interrupted" in names
    assert events[-1]["event"] == "run_ended" and events[-1]["outcome"] == "interrupted"
    with EpisodeStore(store, read_only=True) as s:
        assert [e.outcome for e in s.episodes()] == ["interrupted"]
