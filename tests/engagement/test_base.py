"""The monitor-facing interface: samples, scripted and callback sources, import hygiene."""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest
from hypothesis import given
from hypothesis import strategies as st

from pnpy.engagement import (
    CallbackSource,
    EngagementError,
    EngagementSample,
    EngagementSource,
    ScriptedSource,
)


def test_sample_accepts_unit_interval_and_unknown() -> None:
    assert EngagementSample(1.0, 0.0).value == 0.0
    assert EngagementSample(1.0, 1.0).value == 1.0
    assert EngagementSample(1.0, None).value is None


@pytest.mark.parametrize("value", [-0.01, 1.01, float("nan")])
def test_sample_rejects_values_outside_unit_interval(value: float) -> None:
    with pytest.raises(ValueError):
        EngagementSample(0.0, value)


def test_sample_rejects_non_finite_time() -> None:
    with pytest.raises(ValueError):
        EngagementSample(float("inf"), 0.5)


def test_scripted_source_returns_each_sample_once_when_due() -> None:
    samples = [EngagementSample(t, t / 10) for t in (3.0, 1.0, 2.0)]
    source = ScriptedSource(samples)
    assert isinstance(source, EngagementSource)
    assert source.poll(0.5) == []
    assert [s.t for s in source.poll(2.0)] == [1.0, 2.0]
    assert source.poll(2.5) == []
    assert [s.t for s in source.poll(10.0)] == [3.0]
    assert source.poll(10.0) == []


def test_scripted_source_close_drops_the_rest() -> None:
    source = ScriptedSource([EngagementSample(1.0, 0.5)])
    source.close()
    assert source.poll(5.0) == []


@given(st.lists(st.floats(0, 100), max_size=30), st.lists(st.floats(0, 120), max_size=10))
def test_scripted_source_partitions_samples_by_poll_times(
    times: list[float], polls: list[float]
) -> None:
    source = ScriptedSource([EngagementSample(t, 0.5) for t in times])
    seen: list[float] = []
    for now in sorted(polls) + [1000.0]:
        got = source.poll(now)
        assert all(s.t <= now for s in got)
        seen += [s.t for s in got]
    assert seen == sorted(times)


def test_callback_source_keeps_future_samples_for_later() -> None:
    source = CallbackSource()
    assert isinstance(source, EngagementSource)
    source.push(EngagementSample(2.0, 0.2))
    source.push(EngagementSample(1.0, None))
    source.push(EngagementSample(5.0, 0.9))
    assert source.poll(3.0) == [EngagementSample(1.0, None), EngagementSample(2.0, 0.2)]
    assert source.poll(3.0) == []
    assert source.poll(5.0) == [EngagementSample(5.0, 0.9)]


def test_callback_source_from_many_threads_loses_nothing() -> None:
    source = CallbackSource()

    def producer(k: int) -> None:
        for i in range(500):
            source.push(EngagementSample(k * 1000 + i, 0.5))

    threads = [threading.Thread(target=producer, args=(k,)) for k in range(4)]
    for thread in threads:
        thread.start()
    drained: list[EngagementSample] = []
    while any(t.is_alive() for t in threads):
        drained += source.poll(1e9)
    for thread in threads:
        thread.join()
    drained += source.poll(1e9)
    assert len(drained) == 2000
    assert len({s.t for s in drained}) == 2000


def test_callback_source_bounds_memory_and_ignores_pushes_after_close() -> None:
    source = CallbackSource(max_pending=3)
    for t in range(10):
        source.push(EngagementSample(float(t), 0.5))
    assert [s.t for s in source.poll(100.0)] == [7.0, 8.0, 9.0]
    source.close()
    source.push(EngagementSample(11.0, 0.5))
    assert source.poll(100.0) == []


def test_engagement_error_names_the_file() -> None:
    error = EngagementError("clip.avi", "video has no frames")
    assert str(error) == "clip.avi: video has no frames"
    assert error.path == "clip.avi"


def test_package_and_cli_import_without_torch_or_opencv() -> None:
    code = (
        "import sys\n"
        "for name in ('torch', 'cv2', 'numpy'):\n"
        "    sys.modules[name] = None  # makes any import of it fail\n"
        "import argparse\n"
        "import pnpy.engagement as e\n"
        "import pnpy.cli.engagement as cli\n"
        "import pnpy.engagement.config, pnpy.engagement.pipeline, pnpy.engagement.sources\n"
        "import pnpy.engagement.annotations\n"
        "s = e.ScriptedSource([e.EngagementSample(0.0, 0.5)])\n"
        "assert s.poll(1.0) == [e.EngagementSample(0.0, 0.5)]\n"
        "p = argparse.ArgumentParser(); cli.register(p.add_subparsers())\n"
        "assert 'torch' not in [m for m in sys.modules if sys.modules[m] is not None]\n"
        "print('ok')\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "ok"
