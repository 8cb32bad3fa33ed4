#!/usr/bin/env python3
"""How fast engagement is estimated on this machine's CPU.

Measures predictions per second of the compact model and of the original-size architecture
(ResNeXt-50 32x4d trunk + LSTM of 2048, random weights), and frames per second of the face
baseline, on 640 x 480 BGR frames, preprocessing included. Two ways to predict:

- streaming: what a live source does, one new frame through the trunk per prediction (the other
  window frames' features are cached) plus the LSTM over the window;
- full window: all ``window`` frames through the trunk for every prediction.

The reference is 5 Hz, the rate of the original model on a GTX 1060. Usage:

    python benchmarks/bench_engagement.py [--quick] [--threads 1,2]

Each model is measured at each torch thread count given (default 1 and 2). On a machine that
other work keeps busy, two threads on two cores can be far slower than one: they wait on each
other. ``uptime``'s load average is printed so the numbers can be read in context.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

REFERENCE_HZ = 5.0


def rate(step: Callable[[int], None], seconds: float, min_reps: int, warmup: int = 1) -> float:
    """Calls per second of ``step(i)``, timed over at least ``min_reps`` calls and ``seconds``."""
    for i in range(warmup):
        step(i)
    reps = 0
    start = time.perf_counter()
    while reps < min_reps or time.perf_counter() - start < seconds:
        step(warmup + reps)
        reps += 1
    return reps / (time.perf_counter() - start)


def test_frames(n: int = 16) -> list:
    """640 x 480 BGR frames: a face photograph on gray noise (with scikit-image), else noise."""
    import cv2
    import numpy as np

    rng = np.random.default_rng(0)
    frames = []
    try:
        from skimage import data

        face = cv2.cvtColor(data.astronaut(), cv2.COLOR_RGB2BGR)[16:216, 125:325]
    except ImportError:
        face = None
    for i in range(n):
        frame = rng.integers(100, 156, size=(480, 640, 3), dtype=np.uint8)
        if face is not None:
            top, left = 140 + (i % 3) * 4, 220 + (i % 5) * 4
            frame[top : top + 200, left : left + 200] = face
        frames.append(frame)
    return frames


def bench_model(
    name: str, config: object, frames: list, seconds: float, min_reps: int, threads: int
) -> list[tuple[str, float]]:
    """Streaming and full-window predictions per second of a randomly initialised model."""
    import numpy as np
    import torch

    from pnpy.engagement.model import EngagementNet
    from pnpy.engagement.predictor import ModelEstimator
    from pnpy.engagement.preprocess import normalise, resize_frame

    torch.manual_seed(0)
    net = EngagementNet(config).eval()  # type: ignore[arg-type]
    torch.set_num_threads(threads)
    estimator = ModelEstimator(net, threads=threads)
    period = 1.0 / net.config.frame_rate_hz

    def streaming(i: int) -> None:
        estimator.observe(i * period, frames[i % len(frames)])
        estimator.estimate(i * period)

    def full_window(i: int) -> None:
        window = [frames[(i + k) % len(frames)] for k in range(net.config.window)]
        x = normalise(np.stack([resize_frame(f, net.config) for f in window])[None], net.config)
        with torch.inference_mode():
            net(x)

    tag = f"{threads} thread{'s' if threads > 1 else ''}"
    return [
        (f"{name}, streaming, {tag}", rate(streaming, seconds, min_reps, warmup=net.config.window)),
        (f"{name}, full window, {tag}", rate(full_window, seconds, max(1, min_reps // 4))),
    ]


def bench_baseline(frames: list, seconds: float, min_reps: int) -> tuple[str, float]:
    """Frames per second of the face baseline (detection + estimate)."""
    from pnpy.engagement.baseline import FaceBaseline

    baseline = FaceBaseline()

    def step(i: int) -> None:
        baseline.observe(i / 30, frames[i % len(frames)])
        baseline.estimate(i / 30)

    return ("face baseline (frames)", rate(step, seconds, min_reps))


def main(argv: Sequence[str] | None = None) -> int:
    """Run the measurements and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="short measurements (a smoke run)")
    parser.add_argument("--threads", default="1,2", help="torch CPU thread counts to try (1,2)")
    parser.add_argument("--no-original", action="store_true", help="skip the original-size model")
    args = parser.parse_args(argv)

    import torch

    from pnpy.engagement.config import ModelConfig

    thread_counts = [int(n) for n in str(args.threads).split(",") if n.strip()]
    seconds, min_reps = (0.5, 3) if args.quick else (5.0, 20)
    frames = test_frames()
    rows: list[tuple[str, float]] = []
    compact = ModelConfig()
    original = ModelConfig.original()
    for threads in thread_counts:
        rows += bench_model(
            f"compact {compact.image_size}px", compact, frames, seconds, min_reps, threads
        )
    if not args.no_original:
        for threads in thread_counts:
            rows += bench_model(
                "original ResNeXt-50", original, frames, seconds, max(2, min_reps // 4), threads
            )
    rows.append(bench_baseline(frames, seconds, min_reps))

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"engagement on CPU: {os.cpu_count()} cores, load average {load:.2f}, "
        f"torch {torch.__version__}; window {compact.window} frames; 640 x 480 frames"
    )
    width = max(len(name) for name, _ in rows)
    print(f"{'measurement':<{width}}  {'per second':>10}  {'vs 5 Hz':>8}")
    for name, per_second in rows:
        print(f"{name:<{width}}  {per_second:>10.1f}  {per_second / REFERENCE_HZ:>7.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
