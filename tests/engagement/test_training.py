"""End to end through the CLI: train on a generated labelled video, then predict and plot."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

torch = pytest.importorskip("torch", reason="needs torch (pip install 'pnpy[vision]')")
cv2 = pytest.importorskip("cv2", reason="needs OpenCV (pip install 'pnpy[vision]')")
import numpy as np  # noqa: E402

from pnpy.cli.engagement import main  # noqa: E402
from pnpy.engagement.metrics import spearman  # noqa: E402
from pnpy.engagement.synthetic import write_dataset, write_labelled_video  # noqa: E402

SMALL_MODEL = [
    "--image-size",
    "32",
    "--channels",
    "8,16,32",
    "--hidden",
    "32",
    "--no-progress",
    "--threads",
    "1",
]  # one thread: as fast for a tiny model, and robust on a busy machine


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """Two 60 s clips of a disc following known engagement curves, and a model trained on them."""
    root = tmp_path_factory.mktemp("engagement-train")
    video_dir, annotations = write_dataset(root, n_videos=2, duration_s=60, fps=10, size=40)
    out = root / "model"
    rc = main(
        [
            "train",
            str(video_dir),
            str(annotations),
            "--out",
            str(out),
            "--epochs",
            "20",
            *SMALL_MODEL,
        ]
    )
    assert rc == 0
    doc = json.loads(out.with_suffix(".json").read_text())
    return out, doc


def test_annotations_csv_has_the_documented_columns(tmp_path: Path) -> None:
    _, annotations = write_dataset(tmp_path, n_videos=1, duration_s=3, fps=10, size=24)
    rows = list(csv.DictReader(annotations.open()))
    assert list(rows[0]) == ["video", "time_s", "engagement"]
    assert rows[0]["video"] == "clip0.avi"


def test_training_beats_the_constant_predictor_on_held_out_time(trained: tuple[Path, dict]) -> None:
    out, doc = trained
    metrics = doc["training"]["metrics"]
    assert metrics["n_val"] > 0 and metrics["n_train"] > metrics["n_val"]
    assert metrics["val_mse"] < 0.5 * metrics["constant_mse"]
    assert metrics["val_spearman"] >= 0.6
    assert out.with_suffix(".pt").is_file()
    assert doc["config"]["image_size"] == 32 and doc["config"]["channel_order"] == "RGB"


def test_training_prints_the_papers_metrics(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    video_dir, annotations = write_dataset(tmp_path, n_videos=1, duration_s=30, fps=10, size=24)
    rc = main(
        [
            "train",
            str(video_dir),
            str(annotations),
            "--out",
            str(tmp_path / "m"),
            "--epochs",
            "1",
            "--block-s",
            "5",
            "--image-size",
            "16",
            "--channels",
            "4",
            "--hidden",
            "4",
        ]
    )
    captured = capsys.readouterr()
    assert rc == 0
    assert "MSE" in captured.out and "Spearman" in captured.out
    assert "training" in captured.err  # the progress bar goes to stderr


def test_time_budget_stops_training_and_still_saves(tmp_path: Path) -> None:
    video_dir, annotations = write_dataset(tmp_path, n_videos=1, duration_s=30, fps=10, size=24)
    out = tmp_path / "budget"
    rc = main(
        [
            "train",
            str(video_dir),
            str(annotations),
            "--out",
            str(out),
            "--epochs",
            "1000",
            "--max-minutes",
            "0",
            "--block-s",
            "5",
            "--image-size",
            "16",
            "--channels",
            "4",
            "--hidden",
            "4",
            "--no-progress",
        ]
    )
    assert rc == 0
    metrics = json.loads(out.with_suffix(".json").read_text())["training"]["metrics"]
    assert metrics["stopped"] == "time budget" and metrics["epochs_run"] == 1


def test_predict_writes_a_csv_and_a_png(trained: tuple[Path, dict], tmp_path: Path) -> None:
    model, _ = trained
    clip = write_labelled_video(tmp_path / "unseen.avi", duration_s=30, fps=10, size=40, seed=99)
    out_csv, out_png = tmp_path / "pred.csv", tmp_path / "pred.png"
    rc = main(
        [
            "predict",
            str(clip.video),
            "--model",
            str(model),
            "--csv",
            str(out_csv),
            "--plot",
            str(out_png),
            "--rate",
            "2",
            "--no-progress",
        ]
    )
    assert rc == 0
    rows = list(csv.DictReader(out_csv.open()))
    assert list(rows[0]) == ["time_s", "engagement"]
    times = np.array([float(r["time_s"]) for r in rows])
    values = np.array([float(r["engagement"]) for r in rows])
    assert len(rows) == 60 and np.all(np.diff(times) > 0)
    assert np.all((values >= 0) & (values <= 1))
    truth = np.interp(times, clip.times, clip.engagement)
    assert spearman(values, truth) >= 0.6  # it follows a video it never saw
    image = cv2.imread(str(out_png))
    assert image is not None and image.shape[0] > 100 and image.shape[1] > 100


def test_predict_with_the_baseline_prints_csv_to_stdout(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    clip = write_labelled_video(tmp_path / "c.avi", duration_s=3, fps=10, size=40)
    rc = main(["predict", str(clip.video), "--baseline", "--no-progress"])
    out = capsys.readouterr().out.splitlines()
    assert rc == 0
    assert out[0] == "time_s,engagement"
    assert out[1:] == ["0.000,", "1.000,", "2.000,"]  # no face in a disc video: unknown
