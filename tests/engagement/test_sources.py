"""Live sources on real OpenCV input: video file, image folder, camera, pushed frames."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

cv2 = pytest.importorskip("cv2", reason="needs OpenCV (pip install 'pnpy[vision]')")
import numpy as np  # noqa: E402

from pnpy.engagement.base import EngagementSample, EngagementSource  # noqa: E402
from pnpy.engagement.errors import EngagementError  # noqa: E402
from pnpy.engagement.frames import ImageFolderReader, VideoFileReader  # noqa: E402
from pnpy.engagement.pipeline import Frame, sample_stream  # noqa: E402
from pnpy.engagement.sources import (  # noqa: E402
    FeedSource,
    FrameEngagementSource,
    camera_source,
    image_folder_source,
    open_source,
    video_source,
)
from pnpy.engagement.synthetic import write_labelled_video  # noqa: E402


class Brightness:
    """A trivial estimator: the mean brightness of the newest frame."""

    def __init__(self) -> None:
        self.last: float | None = None

    def observe(self, t: float, image: np.ndarray | None) -> None:
        self.last = None if image is None else float(image.mean()) / 255.0

    def estimate(self, t: float) -> float | None:
        return self.last

    def reset(self) -> None:
        self.last = None


class Exploding(Brightness):
    def estimate(self, t: float) -> float | None:
        raise RuntimeError("model fell over")


def drain(source: EngagementSource, timeout: float = 30.0) -> list[EngagementSample]:
    """Everything a replaying source produces, polled as a monitor would."""
    assert isinstance(source, FrameEngagementSource)
    assert source.wait(timeout)
    samples = source.poll(float("inf"))
    source.close()
    return samples


@pytest.fixture(scope="module")
def clip(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_labelled_video(
        tmp_path_factory.mktemp("src") / "clip.avi", 10.0, fps=25, size=32
    ).video


@pytest.mark.parametrize("rate", [1.0, 2.0, 5.0])
def test_video_source_samples_at_the_configured_rate(clip: Path, rate: float) -> None:
    source = video_source(clip, Brightness(), rate_hz=rate, start=100.0)
    samples = drain(source)
    times = np.array([s.t for s in samples])
    assert len(samples) == int(10 * rate)
    assert np.all(np.diff(times) > 0)
    assert np.allclose(np.diff(times), 1.0 / rate, atol=1.0 / 25)
    assert times[0] == pytest.approx(100.0)
    assert all(s.value is not None and 0 <= s.value <= 1 for s in samples)


def test_poll_returns_only_due_samples_and_each_once(clip: Path) -> None:
    source = video_source(clip, Brightness(), rate_hz=1.0)
    assert source.wait(30)
    first = source.poll(3.5)
    assert [s.t for s in first] == pytest.approx([0.0, 1.0, 2.0, 3.0])
    assert source.poll(3.5) == []
    rest = source.poll(100.0)
    assert [s.t for s in rest] == pytest.approx([4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    source.close()
    assert source.poll(100.0) == []


def test_a_replay_waits_for_polls_instead_of_losing_samples(clip: Path) -> None:
    source = FrameEngagementSource(
        VideoFileReader(clip), Brightness(), rate_hz=5.0, replay=True, max_pending=3
    )
    got: list[EngagementSample] = []
    now = 0.0
    while not (source.finished and now > 10):
        got += source.poll(now)
        now += 0.1
        time.sleep(0.002)
    got += source.poll(float("inf"))
    source.close()
    assert len(got) == 50
    assert np.all(np.diff([s.t for s in got]) > 0)


def test_a_live_source_nobody_polls_keeps_the_newest_samples(clip: Path) -> None:
    source = FrameEngagementSource(VideoFileReader(clip), Brightness(), rate_hz=5.0, max_pending=3)
    assert source.wait(30)
    assert [s.t for s in source.poll(float("inf"))] == pytest.approx([9.4, 9.6, 9.8])
    source.close()


def test_image_folder_source_samples_in_name_order(tmp_path: Path) -> None:
    for i in range(12):
        cv2.imwrite(str(tmp_path / f"img{i}.png"), np.full((16, 16, 3), 20 * i, np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    (tmp_path / "img12.png").write_bytes(b"corrupt")  # unreadable: an unknown sample
    source = image_folder_source(tmp_path, fps=2.0, estimator=Brightness(), rate_hz=1.0)
    samples = drain(source)
    assert [s.t for s in samples] == pytest.approx([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    values = [s.value for s in samples]
    assert values[-1] is None
    known = [v for v in values if v is not None]
    assert known == sorted(known)  # img2 before img10: natural order, brightness grows


def test_camera_that_is_not_there_gives_unknown_samples() -> None:
    source = camera_source(97, Brightness(), rate_hz=20.0, reopen_s=None)
    try:
        samples = _wait_for(source, lambda got: len(got) >= 3)
    finally:
        source.close()
    assert all(s.value is None for s in samples)
    assert "camera 97" in (getattr(source.reader, "last_problem", None) or "")


def test_camera_that_disappears_mid_stream_gives_unknown_samples(clip: Path) -> None:
    # OpenCV opens a file like a device; when it ends, the "camera" has stopped delivering.
    source = camera_source(str(clip), Brightness(), rate_hz=20.0, reopen_s=None)
    try:
        samples = _wait_for(source, lambda got: any(s.value is None for s in got) and len(got) > 3)
    finally:
        source.close()
    values = [s.value for s in samples]
    assert values[0] is not None
    first_unknown = values.index(None)
    assert all(v is None for v in values[first_unknown:])
    assert np.all(np.diff([s.t for s in samples]) > 0)


def test_a_failing_estimator_gives_unknown_samples_not_a_crash(clip: Path) -> None:
    source = video_source(clip, Exploding(), rate_hz=1.0)
    samples = drain(source)
    assert len(samples) == 10 and all(s.value is None for s in samples)
    assert "model fell over" in (source.last_error or "")


def test_feed_source_turns_pushed_frames_into_samples() -> None:
    clock = time.monotonic
    source = FeedSource(Brightness(), rate_hz=10.0, clock=clock, stale_s=0.05)
    try:
        t0 = clock()
        for i in range(6):
            source.push_frame(np.full((8, 8, 3), 255, np.uint8), t0 + 0.1 * i)
            time.sleep(0.01)
        samples = _wait_for(source, lambda got: any(s.value is None for s in got))
    finally:
        source.close()
    assert samples[0].value == pytest.approx(1.0)
    assert samples[-1].value is None  # no frames pushed any more: unknown
    assert np.all(np.diff([s.t for s in samples]) > 0)


def test_open_source_understands_specs(clip: Path, tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((8, 8, 3), np.uint8))
    for spec in (str(clip), str(tmp_path)):
        source = open_source(spec, rate_hz=1.0)
        assert source.wait(30)
        assert source.poll(1e9)
        source.close()
    camera = open_source("camera:96", rate_hz=20.0)
    assert isinstance(camera, FrameEngagementSource)
    camera.close()


@pytest.mark.parametrize("make", [video_source, image_folder_source])
def test_missing_input_raises_a_clear_error(make: object, tmp_path: Path) -> None:
    with pytest.raises(EngagementError, match="nothing-here"):
        make(tmp_path / "nothing-here", estimator=Brightness())  # type: ignore[operator]


def test_readers_stamp_frames_from_their_position(clip: Path, tmp_path: Path) -> None:
    reader = VideoFileReader(clip, start=5.0)
    assert reader.fps == pytest.approx(25.0)
    times = [f.t for f in reader]
    assert len(times) == 250 and times[0] == 5.0 and times[-1] == pytest.approx(5.0 + 249 / 25)
    cv2.imwrite(str(tmp_path / "x.jpg"), np.zeros((8, 8, 3), np.uint8))
    assert [f.t for f in ImageFolderReader(tmp_path, fps=4.0)] == [0.0]


def test_sample_stream_skips_over_gaps_in_frame_time() -> None:
    frames = [Frame(t, np.zeros((2, 2, 3), np.uint8)) for t in (0.0, 0.5, 1.0, 4.2, 4.9, 5.2)]
    samples = list(sample_stream(frames, Brightness(), rate_hz=1.0))
    assert [s.t for s in samples] == [0.0, 1.0, 4.2, 5.2]


def _wait_for(
    source: EngagementSource, done: object, timeout: float = 20.0
) -> list[EngagementSample]:
    got: list[EngagementSample] = []
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        got += source.poll(time.monotonic() + 1.0)
        if done(got):  # type: ignore[operator]
            return got
        time.sleep(0.02)
    raise AssertionError(f"source produced only {got}")
