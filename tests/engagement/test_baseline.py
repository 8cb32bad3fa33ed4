"""The weight-free face baseline on real photographs and real OpenCV detection."""

from __future__ import annotations

from pathlib import Path

import pytest

cv2 = pytest.importorskip("cv2", reason="needs OpenCV (pip install 'pnpy[vision]')")
import numpy as np  # noqa: E402

from pnpy.engagement.baseline import BaselineConfig, FaceBaseline  # noqa: E402
from pnpy.engagement.sources import image_folder_source  # noqa: E402


@pytest.fixture(scope="module")
def astronaut() -> np.ndarray:
    """scikit-image's 'astronaut' photograph (bundled with the package), as an OpenCV BGR frame."""
    data = pytest.importorskip("skimage.data", reason="needs scikit-image's sample photographs (pip install 'pnpy[vision]')")
    return cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR)


@pytest.fixture(scope="module")
def face(astronaut: np.ndarray) -> np.ndarray:
    return astronaut[16:216, 125:325]  # her head with some margin


def scene(face: np.ndarray, top: int, left: int, scale: float = 1.0) -> np.ndarray:
    """A 640 x 480 gray view with the face pasted at (top, left)."""
    canvas = np.full((480, 640, 3), 128, np.uint8)
    patch = cv2.resize(face, None, fx=scale, fy=scale) if scale != 1.0 else face
    h, w = patch.shape[:2]
    canvas[top : top + h, left : left + w] = patch
    return canvas


def one_frame_value(image: np.ndarray) -> float | None:
    baseline = FaceBaseline()
    baseline.observe(0.0, image)
    return baseline.estimate(0.0)


def test_finds_the_face_in_a_real_photograph(astronaut: np.ndarray) -> None:
    found = FaceBaseline().detect(astronaut)
    assert found.kind == "frontal"
    # her face is around x 177..272, y 66..161 of the 512 x 512 photograph
    assert 0.35 < found.cx < 0.53 and 0.13 < found.cy < 0.32
    value = one_frame_value(astronaut)
    assert value is not None and 0.4 < value <= 1.0


def test_a_centred_face_is_more_engaged_than_one_in_the_corner(face: np.ndarray) -> None:
    centred = one_frame_value(scene(face, 140, 220))
    corner = one_frame_value(scene(face, 0, 0))
    assert centred is not None and corner is not None
    assert centred > corner


def test_a_nearer_face_is_more_engaged_than_a_farther_one(face: np.ndarray) -> None:
    near = one_frame_value(scene(face, 140, 220))
    far = one_frame_value(scene(face, 190, 270, scale=0.5))
    assert near is not None and far is not None
    assert near > far


def test_nobody_in_view_is_unknown_or_the_configured_value() -> None:
    empty = np.full((480, 640, 3), 128, np.uint8)
    assert one_frame_value(empty) is None
    baseline = FaceBaseline(BaselineConfig(nobody_value=0.0))
    baseline.observe(0.0, empty)
    assert baseline.estimate(0.0) == 0.0


def test_a_face_that_comes_and_goes_is_less_engaged(face: np.ndarray) -> None:
    present = scene(face, 140, 220)
    empty = np.full((480, 640, 3), 128, np.uint8)
    steady, flicker = FaceBaseline(), FaceBaseline()
    for i in range(8):
        steady.observe(i * 0.2, present)
        flicker.observe(i * 0.2, present if i % 2 else empty)
    steady_value, flicker_value = steady.estimate(1.4), flicker.estimate(1.4)
    assert steady_value is not None and flicker_value is not None
    assert flicker_value < steady_value


def test_history_is_forgotten_after_the_person_leaves(face: np.ndarray) -> None:
    baseline = FaceBaseline(BaselineConfig(history_s=1.0))
    baseline.observe(0.0, scene(face, 140, 220))
    baseline.observe(5.0, np.full((480, 640, 3), 128, np.uint8))
    assert baseline.estimate(5.0) is None


def test_baseline_source_over_an_image_folder(face: np.ndarray, tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "0.png"), scene(face, 140, 220))
    cv2.imwrite(str(tmp_path / "1.png"), np.full((480, 640, 3), 128, np.uint8))
    source = image_folder_source(tmp_path, fps=0.25, rate_hz=1.0)  # 4 s apart: no shared history
    assert source.wait(30)
    samples = source.poll(100.0)
    source.close()
    assert [s.t for s in samples] == [0.0, 4.0]
    assert samples[0].value is not None and samples[0].value > 0.4
    assert samples[1].value is None
