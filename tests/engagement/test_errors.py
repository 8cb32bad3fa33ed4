"""Bad input through the commands: one clear line naming the file, non-zero exit, no traceback."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

cv2 = pytest.importorskip("cv2", reason="needs OpenCV (pip install 'pnpy[vision]')")
pytest.importorskip("torch", reason="needs torch (pip install 'pnpy[vision]')")
import numpy as np  # noqa: E402

from pnpy.cli.engagement import main  # noqa: E402
from pnpy.engagement.synthetic import write_dataset, write_labelled_video  # noqa: E402

TINY = ["--image-size", "16", "--channels", "4", "--hidden", "4", "--no-progress"]


def fails_clearly(argv: list[str], capsys: pytest.CaptureFixture[str], *names: str) -> str:
    rc = main(argv)
    err = capsys.readouterr().err.strip()
    assert rc != 0
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    assert err.startswith("pnpy engagement: error: ")
    for name in names:
        assert name in err
    return err


def train_fails_clearly(
    video_dir: Path, annotations: Path, capsys: pytest.CaptureFixture[str], *names: str
) -> str:
    """`fails_clearly` for ``train`` (a tiny model) on ``video_dir`` with the ``annotations`` file."""
    return fails_clearly(
        ["train", str(video_dir), str(annotations), "--out", str(video_dir / "m"), *TINY], capsys, *names
    )


@pytest.fixture()
def empty_video(tmp_path: Path) -> Path:
    path = tmp_path / "empty.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 10, (32, 32))
    writer.release()  # a valid container with no frame in it
    return path


@pytest.fixture()
def corrupt_video(tmp_path: Path) -> Path:
    path = tmp_path / "corrupt.avi"
    path.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
    return path


def test_predict_on_a_missing_video(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    fails_clearly(["predict", str(tmp_path / "gone.avi"), "--baseline"], capsys, "gone.avi")


def test_predict_on_an_empty_video(empty_video: Path, capsys: pytest.CaptureFixture[str]) -> None:
    err = fails_clearly(["predict", str(empty_video), "--baseline"], capsys, "empty.avi")
    assert "no frames" in err


def test_predict_on_a_corrupt_video(
    corrupt_video: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    fails_clearly(["predict", str(corrupt_video), "--baseline"], capsys, "corrupt.avi")


def test_predict_on_an_empty_image_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    (tmp_path / "frames").mkdir()
    fails_clearly(
        ["predict", str(tmp_path / "frames"), "--baseline"], capsys, "frames", "no images"
    )


def test_predict_with_a_missing_or_damaged_model(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    clip = write_labelled_video(tmp_path / "c.avi", 2, fps=10, size=24).video
    fails_clearly(["predict", str(clip), "--model", str(tmp_path / "nope")], capsys, "nope.pt")
    (tmp_path / "bad.pt").write_bytes(b"\x00garbage")
    (tmp_path / "bad.json").write_text("{not json")
    fails_clearly(["predict", str(clip), "--model", str(tmp_path / "bad")], capsys, "bad.json")


def test_predict_to_an_unwritable_place(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    clip = write_labelled_video(tmp_path / "c.avi", 2, fps=10, size=24).video
    blocker = tmp_path / "file"
    blocker.write_text("x")
    fails_clearly(
        ["predict", str(clip), "--baseline", "--csv", str(blocker / "out.csv")], capsys, "out.csv"
    )
    fails_clearly(
        ["predict", str(clip), "--baseline", "--plot", str(tmp_path)], capsys, str(tmp_path)
    )


@pytest.fixture()
def dataset(tmp_path: Path) -> tuple[Path, Path]:
    return write_dataset(tmp_path, n_videos=1, duration_s=20, fps=10, size=24)


def test_train_with_a_missing_annotations_file(
    dataset: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = dataset
    train_fails_clearly(video_dir, annotations.with_name("x.csv"), capsys, "x.csv")


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("clip,time,value\nclip0.avi,1,0.5\n", "video,time_s,engagement"),
        ("video,time_s,engagement\nclip0.avi,1,1.5\n", "line 2"),
        ("video,time_s,engagement\nclip0.avi,one,0.5\n", "line 2"),
        ("video,time_s,engagement\n", "no annotations"),
    ],
)
def test_train_with_a_bad_annotations_file(
    dataset: tuple[Path, Path], content: str, expected: str, capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = dataset
    annotations.write_text(content)
    train_fails_clearly(video_dir, annotations, capsys, "annotations.csv", expected)


def test_train_on_a_video_that_is_not_there_or_corrupt(
    dataset: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = dataset
    annotations.write_text("video,time_s,engagement\nmissing.avi,1,0.5\n")
    train_fails_clearly(video_dir, annotations, capsys, "missing.avi")
    (video_dir / "broken.avi").write_bytes(b"\x00" * 1000)
    annotations.write_text("video,time_s,engagement\nbroken.avi,1,0.5\n")
    train_fails_clearly(video_dir, annotations, capsys, "broken.avi")


def test_train_with_annotations_past_the_end(
    dataset: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = dataset
    annotations.write_text("video,time_s,engagement\nclip0.avi,1,0.5\nclip0.avi,95,0.5\n")
    train_fails_clearly(video_dir, annotations, capsys, "clip0.avi", "past the end")


def test_train_with_too_little_data_to_validate(
    dataset: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = dataset
    annotations.write_text("video,time_s,engagement\nclip0.avi,1,0.5\nclip0.avi,2,0.6\n")
    train_fails_clearly(video_dir, annotations, capsys, "validation")


def test_a_real_process_exits_non_zero_without_a_traceback(tmp_path: Path) -> None:
    code = "import sys; from pnpy.cli.engagement import main; sys.exit(main())"
    result = subprocess.run(
        [sys.executable, "-c", code, "predict", str(tmp_path / "gone.mp4"), "--baseline"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 1
    assert result.stderr.strip().splitlines() == [
        f"pnpy engagement: error: {tmp_path / 'gone.mp4'}: no such video file"
    ]


def test_without_the_vision_extra_the_commands_say_so(tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['torch'] = None\n"
        "from pnpy.cli.engagement import main; sys.exit(main())"
    )
    result = subprocess.run(
        [sys.executable, "-c", code, "predict", str(tmp_path / "x.avi"), "--baseline"],
        capture_output=True,
        text=True,
    )
    assert result.returncode == 1
    assert "Traceback" not in result.stderr
    assert "vision" in result.stderr and len(result.stderr.strip().splitlines()) == 1


def test_without_tqdm_or_matplotlib_predict_still_runs_or_says_why(tmp_path: Path) -> None:
    clip = write_labelled_video(tmp_path / "c.avi", 2, fps=10, size=24).video
    code = (
        "import sys; sys.modules['tqdm'] = None; sys.modules['matplotlib'] = None\n"
        "from pnpy.cli.engagement import main; sys.exit(main())"
    )
    ok = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "predict",
            str(clip),
            "--baseline",
            "--csv",
            str(tmp_path / "o.csv"),
        ],
        capture_output=True,
        text=True,
    )
    assert ok.returncode == 0, ok.stderr
    assert (tmp_path / "o.csv").read_text().startswith("time_s,engagement")
    no_plot = subprocess.run(
        [
            sys.executable,
            "-c",
            code,
            "predict",
            str(clip),
            "--baseline",
            "--plot",
            str(tmp_path / "o.png"),
        ],
        capture_output=True,
        text=True,
    )
    assert no_plot.returncode == 1
    assert no_plot.stderr.strip().splitlines() == [
        "pnpy engagement: error: matplotlib: not installed; plots need it: "
        "pip install 'pnpy[report]'"
    ]


def test_train_to_an_unwritable_model_path_fails_before_training(
    dataset: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = dataset
    blocker = video_dir.parent / "blocker"
    blocker.write_text("a file, not a folder")
    fails_clearly(
        ["train", str(video_dir), str(annotations), "--out", str(blocker / "m"), *TINY],
        capsys,
        "blocker",
    )
