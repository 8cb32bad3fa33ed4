"""Training by regression on continuous annotations, as in Del Duchetto et al. 2020.

Mean squared error between the sigmoid output and the annotation, Adam, a validation split of
held-out blocks of time, early stopping on validation MSE (the best epoch's weights are kept) and
an optional wall-clock budget. Reports the paper's metrics on the validation windows, next to a
constant predictor (the training mean) for scale.
"""

from __future__ import annotations

import copy
import sys
import time
from dataclasses import dataclass, field
from typing import Any, TextIO

import numpy as np
import torch
from torch import nn

from pnpy.engagement.config import ModelConfig
from pnpy.engagement.dataset import WindowSet, validation_split
from pnpy.engagement.metrics import mse, spearman
from pnpy.engagement.model import EngagementNet, load_trunk_weights, pick_device
from pnpy.engagement.preprocess import normalise
from pnpy.engagement.progress import progress_bar


@dataclass(frozen=True)
class TrainOptions:
    """How to train; ``max_minutes`` bounds the wall-clock time (``None``: no bound)."""

    epochs: int = 30
    batch_size: int = 16
    lr: float = 1e-3
    weight_decay: float = 1e-4
    val_fraction: float = 0.2
    block_s: float = 10.0
    patience: int = 5
    max_minutes: float | None = None
    seed: int = 0
    device: str = "auto"
    augment: bool = True
    progress: bool = True
    trunk_weights: str | None = None
    threads: int | None = None


@dataclass
class TrainResult:
    """The trained model (best validation epoch) and what training measured."""

    model: EngagementNet
    metrics: dict[str, Any]
    history: list[dict[str, float]] = field(default_factory=list)


def _batch(
    data: WindowSet, index: np.ndarray, config: ModelConfig, flip: np.ndarray | None
) -> torch.Tensor:
    images = data.frames[data.windows[index]]  # (B, W, N, N, 3) uint8
    if flip is not None and flip.any():
        images = images.copy()
        images[flip] = images[flip][:, :, :, ::-1]
    return normalise(images, config)


def predict_windows(
    model: EngagementNet, data: WindowSet, index: np.ndarray, batch_size: int = 32
) -> np.ndarray:
    """Model output for the given windows, in eval mode."""
    device = next(model.parameters()).device
    model.eval()
    out: list[np.ndarray] = []
    with torch.inference_mode():
        for start in range(0, index.size, batch_size):
            x = _batch(data, index[start : start + batch_size], model.config, None).to(device)
            out.append(model(x).float().cpu().numpy())
    return np.concatenate(out) if out else np.zeros(0, dtype=np.float32)


def _finite(x: float) -> float | None:
    return None if not np.isfinite(x) else float(x)


def train_model(
    data: WindowSet, config: ModelConfig, options: TrainOptions, log: TextIO | None = None
) -> TrainResult:
    """Train a model on ``data``; see the module docstring. Progress goes to ``log`` (stderr)."""
    if options.threads is not None:
        torch.set_num_threads(options.threads)  # OpenMP's setting: this thread only
    torch.manual_seed(options.seed)
    rng = np.random.default_rng(options.seed)
    device = pick_device(options.device)
    train_idx, val_idx = validation_split(
        data, options.val_fraction, options.block_s, config.window_span_s, options.seed
    )
    model = EngagementNet(config)
    if options.trunk_weights:
        load_trunk_weights(model, options.trunk_weights)
    model.to(device)
    optimiser = torch.optim.Adam(
        model.parameters(), lr=options.lr, weight_decay=options.weight_decay
    )
    loss_fn = nn.MSELoss()
    y_val = data.targets[val_idx]
    train_mean = float(data.targets[train_idx].mean())
    deadline = (
        None if options.max_minutes is None else time.monotonic() + 60.0 * options.max_minutes
    )
    per_epoch = -(-train_idx.size // options.batch_size)
    best_state = copy.deepcopy(model.state_dict())
    best: dict[str, float] = {"val_mse": float("inf"), "epoch": 0.0}
    history: list[dict[str, float]] = []
    stopped = "epochs"
    bad_epochs = 0
    bar = progress_bar(
        enabled=options.progress,
        total=options.epochs * per_epoch,
        file=log or sys.stderr,
        unit="batch",
        desc="training",
    )
    try:
        for epoch in range(1, options.epochs + 1):
            model.train()
            order = rng.permutation(train_idx)
            losses: list[float] = []
            out_of_time = False
            for start in range(0, order.size, options.batch_size):
                index = order[start : start + options.batch_size]
                flip = rng.random(index.size) < 0.5 if options.augment else None
                x = _batch(data, index, config, flip).to(device)
                y = torch.from_numpy(data.targets[index]).to(device)
                optimiser.zero_grad(set_to_none=True)
                loss = loss_fn(model(x), y)
                loss.backward()
                optimiser.step()
                losses.append(loss.item())
                bar.update(1)
                if deadline is not None and time.monotonic() >= deadline:
                    out_of_time = True
                    break
            predicted = predict_windows(model, data, val_idx, options.batch_size * 2)
            row = {
                "epoch": float(epoch),
                "train_mse": float(np.mean(losses)),
                "val_mse": mse(predicted, y_val),
                "val_spearman": spearman(predicted, y_val),
            }
            history.append(row)
            bar.set_postfix(val_mse=f"{row['val_mse']:.4f}")
            if row["val_mse"] < best["val_mse"] - 1e-7:
                best, bad_epochs = row, 0
                best_state = copy.deepcopy(model.state_dict())
            else:
                bad_epochs += 1
            if out_of_time:
                stopped = "time budget"
                break
            if bad_epochs >= options.patience:
                stopped = "early stopping"
                break
    finally:
        bar.close()
    model.load_state_dict(best_state)
    model.eval()
    metrics: dict[str, Any] = {
        "val_mse": float(best["val_mse"]),
        "val_spearman": _finite(best.get("val_spearman", float("nan"))),
        "constant_mse": mse(np.full_like(y_val, train_mean), y_val),
        "train_mean": train_mean,
        "best_epoch": int(best["epoch"]),
        "epochs_run": len(history),
        "stopped": stopped,
        "n_train": int(train_idx.size),
        "n_val": int(val_idx.size),
    }
    return TrainResult(model=model, metrics=metrics, history=history)
