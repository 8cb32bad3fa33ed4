"""The ``pnpy engagement train|predict`` commands.

``register(subparsers)`` adds them to the main ``pnpy`` parser; ``main(argv)`` runs them alone.
Importing this module needs neither torch nor OpenCV; the commands import them when they run.
Every expected failure (a missing, empty or corrupt file, a bad CSV, a missing model, the vision
extra not installed) is one line on stderr and exit status 1, never a traceback.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pnpy.engagement.errors import EngagementError, require_vision

PROG = "pnpy engagement"


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text}")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def _non_negative_float(text: str) -> float:
    value = float(text)
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"must be zero or more, got {text}")
    return value


def register(subparsers: Any) -> None:
    """Add the ``engagement`` command (``train``, ``predict``) to an argparse subparsers object."""
    parser = subparsers.add_parser(
        "engagement",
        help="engagement from the camera: train a model, predict on a video",
        description="Engagement from the robot's camera (Del Duchetto et al. 2020 model, "
        "or a face-detection baseline that needs no training).",
    )
    commands = parser.add_subparsers(dest="engagement_command", metavar="{train,predict}")
    commands.required = True
    parser.set_defaults(func=run)

    train = commands.add_parser(
        "train",
        help="train a model on annotated videos",
        description="Train the CNN + LSTM engagement model by regression on continuous "
        "annotations, with a validation split and early stopping.",
    )
    train.add_argument("video_dir", type=Path, help="folder holding the videos")
    train.add_argument("annotations", type=Path, help="CSV with columns video,time_s,engagement")
    train.add_argument(
        "--out", type=Path, required=True, help="model path: writes OUT.pt and OUT.json"
    )
    train.add_argument(
        "--epochs", type=_positive_int, default=30, help="at most this many epochs (30)"
    )
    train.add_argument(
        "--max-minutes", type=_non_negative_float, help="wall-clock budget for training"
    )
    train.add_argument(
        "--trunk",
        choices=("compact", "resnext50"),
        default="compact",
        help="per-frame CNN: compact (CPU, default) or resnext50 (GPU)",
    )
    train.add_argument(
        "--original",
        action="store_true",
        help="the original-size model: resnext50, 224 px, LSTM of 2048",
    )
    train.add_argument("--image-size", type=_positive_int, help="square input side in pixels (64)")
    train.add_argument("--window", type=_positive_int, help="frames per window (10)")
    train.add_argument("--frame-rate", type=_positive_float, help="window frames per second (5)")
    train.add_argument("--hidden", type=_positive_int, help="LSTM hidden size (64)")
    train.add_argument(
        "--channels",
        type=lambda s: tuple(_positive_int(c) for c in s.split(",")),
        help="compact trunk channels per stage, e.g. 16,32,64,128",
    )
    train.add_argument("--batch-size", type=_positive_int, default=16)
    train.add_argument("--lr", type=_positive_float, default=1e-3)
    train.add_argument("--val-fraction", type=_positive_float, default=0.2)
    train.add_argument(
        "--block-s",
        type=_positive_float,
        default=10.0,
        help="validation holds out whole blocks of this many seconds (10)",
    )
    train.add_argument(
        "--patience",
        type=_positive_int,
        default=5,
        help="stop after this many epochs without validation improvement (5)",
    )
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--device", default="auto", help="auto, cpu, cuda, cuda:1, ...")
    train.add_argument(
        "--trunk-weights", type=Path, help="initialise the trunk from this state dict"
    )
    train.add_argument("--threads", type=_positive_int, help="torch CPU threads (default: torch's)")
    train.add_argument("--no-augment", action="store_true", help="no random horizontal flips")
    train.add_argument("--no-progress", action="store_true", help="no progress bar")

    predict = commands.add_parser(
        "predict",
        help="predict engagement over a video or image folder",
        description="Predict engagement over a video (or a folder of images) and write a CSV "
        "(time_s,engagement; empty when unknown) and/or a plot.",
    )
    predict.add_argument("video", type=Path, help="video file, or folder of images")
    which = predict.add_mutually_exclusive_group(required=True)
    which.add_argument("--model", type=Path, help="trained model (MODEL.pt with MODEL.json)")
    which.add_argument("--baseline", action="store_true", help="the face-detection baseline")
    predict.add_argument("--csv", type=Path, help="write time_s,engagement here (default: stdout)")
    predict.add_argument("--plot", type=Path, help="write a PNG plot here")
    predict.add_argument("--rate", type=_positive_float, default=1.0, help="samples per second (1)")
    predict.add_argument(
        "--fps",
        type=_positive_float,
        default=1.0,
        help="images per second when VIDEO is a folder (1)",
    )
    predict.add_argument("--device", default="cpu")
    predict.add_argument(
        "--threads",
        type=_positive_int,
        default=1,
        help="torch CPU threads for the model (1: fastest for the compact model)",
    )
    predict.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    """Run the chosen sub-command; expected failures are one line on stderr and status 1."""
    try:
        require_vision()
        _quiet_opencv_logs()
        if args.engagement_command == "train":
            return _train(args)
        return _predict(args)
    except EngagementError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


def main(argv: Sequence[str] | None = None) -> int:
    """``pnpy engagement ...`` on its own: ``main(["train", ...])``."""
    parser = argparse.ArgumentParser(prog="pnpy")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["engagement", *(sys.argv[1:] if argv is None else argv)])
    return int(args.func(args))


def _quiet_opencv_logs() -> None:
    import cv2

    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is not None:
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)


def _model_config(args: argparse.Namespace) -> Any:
    from pnpy.engagement.config import ModelConfig

    base = ModelConfig.original() if args.original else ModelConfig(trunk=args.trunk)
    changes = {
        key: value
        for key, value in (
            ("image_size", args.image_size),
            ("window", args.window),
            ("frame_rate_hz", args.frame_rate),
            ("hidden", args.hidden),
            ("compact_channels", args.channels),
        )
        if value is not None
    }
    try:
        return base.with_(**changes)
    except ValueError as exc:
        raise EngagementError(f"{PROG} train", str(exc)) from None


def _train(args: argparse.Namespace) -> int:
    from pnpy.engagement.annotations import read_annotations
    from pnpy.engagement.config import model_paths
    from pnpy.engagement.dataset import build_windows
    from pnpy.engagement.model import save_model
    from pnpy.engagement.train import TrainOptions, train_model

    if not 0 < args.val_fraction < 1:
        raise EngagementError(f"{PROG} train", "--val-fraction must be between 0 and 1")
    config = _model_config(args)
    for out in model_paths(args.out):
        _check_writable(out)  # before hours of training, not after
    annotations = read_annotations(args.annotations)
    progress = not args.no_progress

    def announce(name: str) -> None:
        if progress:
            print(f"reading {name}", file=sys.stderr)

    data = build_windows(args.video_dir, annotations, config, announce)
    options = TrainOptions(
        epochs=args.epochs,
        batch_size=args.batch_size,
        lr=args.lr,
        val_fraction=args.val_fraction,
        block_s=args.block_s,
        patience=args.patience,
        max_minutes=args.max_minutes,
        seed=args.seed,
        device=args.device,
        augment=not args.no_augment,
        progress=progress,
        trunk_weights=str(args.trunk_weights) if args.trunk_weights else None,
        threads=args.threads,
    )
    result = train_model(data, config, options)
    info = {
        "metrics": result.metrics,
        "history": result.history,
        "videos": data.videos,
        "annotations": str(args.annotations),
    }
    pt_path, json_path = save_model(result.model, args.out, _json_safe(info))
    m = result.metrics
    rho = "n/a" if m["val_spearman"] is None else f"{m['val_spearman']:.3f}"
    print(
        f"validation ({m['n_val']} windows, best epoch {m['best_epoch']} of {m['epochs_run']}, "
        f"stopped by {m['stopped']}): MSE {m['val_mse']:.4f} "
        f"(constant predictor {m['constant_mse']:.4f}), Spearman rho {rho}"
    )
    print(f"saved {pt_path} and {json_path}")
    return 0


def _json_safe(value: Any) -> Any:
    """NaN and infinities become null, so the JSON stays standard."""
    if isinstance(value, float):
        return value if value == value and abs(value) != float("inf") else None
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_json_safe(v) for v in value]
    return value


def _predict(args: argparse.Namespace) -> int:
    from pnpy.engagement.frames import open_frames
    from pnpy.engagement.pipeline import sample_stream
    from pnpy.engagement.plot import plot_samples, require_matplotlib
    from pnpy.engagement.progress import progress_bar
    from pnpy.engagement.sources import make_estimator

    for out in (args.csv, args.plot):
        if out is not None:
            _check_writable(out)
    if args.plot is not None:
        require_matplotlib()
    reader = open_frames(args.video, fps=args.fps)
    estimator = make_estimator(None if args.baseline else args.model, args.device, args.threads)
    frames = progress_bar(
        reader,
        enabled=not args.no_progress,
        total=reader.frame_count,
        unit="frame",
        desc="predicting",
    )
    try:
        samples = list(sample_stream(frames, estimator, args.rate))
    finally:
        frames.close()
        reader.close()
    if not samples:
        raise EngagementError(args.video, "no frames to predict on")
    if args.csv is not None:
        try:
            with args.csv.open("w", newline="", encoding="utf-8") as handle:
                _write_csv(handle, samples)
        except OSError as exc:
            raise EngagementError(args.csv, f"cannot write CSV: {exc.strerror or exc}") from None
    elif args.plot is None:
        _write_csv(sys.stdout, samples)
    if args.plot is not None:
        plot_samples(samples, args.plot, title=args.video.name)
    known = [s.value for s in samples if s.value is not None]
    mean = f"{sum(known) / len(known):.3f}" if known else "n/a"
    written = ", ".join(str(p) for p in (args.csv, args.plot) if p is not None)
    print(
        f"{len(samples)} samples ({len(samples) - len(known)} unknown), mean engagement {mean}"
        + (f"; wrote {written}" if written else ""),
        file=sys.stderr,
    )
    return 0


def _check_writable(path: Path) -> None:
    """Fail before a long prediction, not after it, when an output cannot be written."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EngagementError(path, f"cannot create its folder: {exc.strerror or exc}") from None
    if path.is_dir() or not os.access(path.parent, os.W_OK):
        raise EngagementError(path, "cannot be written")


def _write_csv(handle: Any, samples: Sequence[Any]) -> None:
    writer = csv.writer(handle, lineterminator="\n")
    writer.writerow(["time_s", "engagement"])
    for s in samples:
        writer.writerow([f"{s.t:.3f}", "" if s.value is None else f"{s.value:.4f}"])
