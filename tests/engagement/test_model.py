"""The CNN + LSTM model: shapes, original-size architecture, preprocessing, saving, streaming."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

torch = pytest.importorskip("torch", reason="needs torch (pip install 'pnpy[vision]')")
cv2 = pytest.importorskip("cv2", reason="needs OpenCV (pip install 'pnpy[vision]')")
import numpy as np  # noqa: E402

from pnpy.engagement.config import ModelConfig, model_paths  # noqa: E402
from pnpy.engagement.errors import EngagementError  # noqa: E402
from pnpy.engagement.model import (  # noqa: E402
    EngagementNet,
    load_model,
    load_trunk_weights,
    save_model,
)
from pnpy.engagement.predictor import ModelEstimator  # noqa: E402
from pnpy.engagement.preprocess import normalise, resize_frame  # noqa: E402

TINY = ModelConfig(image_size=32, compact_channels=(8, 16), hidden=16, window=4)


def test_compact_model_maps_windows_to_unit_interval() -> None:
    torch.manual_seed(0)
    net = EngagementNet(TINY).eval()
    x = torch.randn(3, TINY.window, 3, 32, 32) * 3
    y = net(x)
    assert y.shape == (3,)
    assert bool(((y > 0) & (y < 1)).all())


def test_resnext50_trunk_has_the_published_size() -> None:
    from pnpy.engagement.resnext import ResNeXt50Trunk

    trunk = ResNeXt50Trunk()
    # ResNeXt-50 32x4d has 25,028,904 parameters with its 1000-class head (2048*1000 + 1000).
    assert sum(p.numel() for p in trunk.parameters()) == 25_028_904 - 2_049_000
    grouped = [m for m in trunk.modules() if isinstance(m, torch.nn.Conv2d) and m.groups == 32]
    assert len(grouped) == 3 + 4 + 6 + 3
    assert [m.in_channels // m.groups for m in grouped[:1]] == [4]  # 32 groups x 4 channels
    assert trunk(torch.zeros(1, 3, 64, 64)).shape == (1, 2048)


def test_original_configuration_is_resnext_with_a_2048_lstm() -> None:
    config = ModelConfig.original()
    assert (config.trunk, config.image_size, config.hidden, config.window) == (
        "resnext50",
        224,
        2048,
        10,
    )
    net = EngagementNet(config.with_(window=2)).eval()
    assert net.lstm.hidden_size == 2048 and net.lstm.num_layers == 1
    assert net.lstm.input_size == 2048
    with torch.inference_mode():
        y = net(torch.zeros(1, 2, 3, 64, 64))
    assert y.shape == (1,) and 0 < float(y) < 1


def test_preprocessing_converts_bgr_to_rgb_and_normalises() -> None:
    blue_bgr = np.zeros((40, 60, 3), np.uint8)
    blue_bgr[..., 0] = 255  # OpenCV frames are BGR: this frame is pure blue
    small = resize_frame(blue_bgr, TINY)
    assert small.shape == (32, 32, 3) and small.dtype == np.uint8
    assert small[..., 2].min() == 255 and small[..., :2].max() == 0  # blue is last in RGB
    x = normalise(small[None], TINY)
    assert x.shape == (1, 3, 32, 32)
    assert float(x[0, 0].mean()) == pytest.approx((0 - 0.485) / 0.229, abs=1e-5)
    assert float(x[0, 2].mean()) == pytest.approx((1 - 0.406) / 0.225, abs=1e-5)


def test_gray_frames_are_accepted() -> None:
    assert resize_frame(np.full((20, 20), 7, np.uint8), TINY).shape == (32, 32, 3)


def test_config_round_trips_through_json() -> None:
    config = ModelConfig.original().with_(frame_rate_hz=2.5)
    assert ModelConfig.from_dict(json.loads(json.dumps(config.to_dict()))) == config
    with pytest.raises(ValueError):
        ModelConfig.from_dict({"trunk": "vgg"})
    with pytest.raises(ValueError):
        ModelConfig.from_dict({"colour": "red"})


def test_model_paths_put_the_json_beside_the_weights(tmp_path: Path) -> None:
    assert model_paths(tmp_path / "m") == (tmp_path / "m.pt", tmp_path / "m.json")
    assert model_paths(tmp_path / "m.pt") == (tmp_path / "m.pt", tmp_path / "m.json")


def test_save_and_load_give_the_same_predictions(tmp_path: Path) -> None:
    torch.manual_seed(1)
    net = EngagementNet(TINY).eval()
    pt, js = save_model(net, tmp_path / "model", {"metrics": {"val_mse": 0.1}})
    assert pt.is_file() and js.is_file()
    loaded, info = load_model(tmp_path / "model")
    assert info["metrics"]["val_mse"] == 0.1
    x = torch.rand(2, TINY.window, 3, 32, 32)
    with torch.inference_mode():
        assert torch.allclose(net(x), loaded(x))


def test_loading_a_damaged_model_is_one_clear_error(tmp_path: Path) -> None:
    net = EngagementNet(TINY)
    save_model(net, tmp_path / "model", {})
    (tmp_path / "model.pt").write_bytes(b"not a torch file")
    with pytest.raises(EngagementError, match="model.pt"):
        load_model(tmp_path / "model")
    save_model(net, tmp_path / "model", {})
    doc = json.loads((tmp_path / "model.json").read_text())
    doc["config"]["hidden"] = 99
    (tmp_path / "model.json").write_text(json.dumps(doc))
    with pytest.raises(EngagementError, match="do not match"):
        load_model(tmp_path / "model")
    (tmp_path / "model.json").unlink()
    with pytest.raises(EngagementError, match="model.json"):
        load_model(tmp_path / "model")


def test_trunk_weights_load_from_a_classifier_state_dict(tmp_path: Path) -> None:
    source = EngagementNet(TINY)
    state = dict(source.trunk.state_dict())
    state["fc.weight"] = torch.zeros(10, 16)  # a classifier head is ignored
    torch.save(state, tmp_path / "trunk.pt")
    target = EngagementNet(TINY)
    load_trunk_weights(target, tmp_path / "trunk.pt")
    for key, value in source.trunk.state_dict().items():
        assert torch.equal(value, target.trunk.state_dict()[key])
    other = EngagementNet(TINY.with_(compact_channels=(4, 8)))
    with pytest.raises(EngagementError, match="trunk.pt"):
        load_trunk_weights(other, tmp_path / "trunk.pt")


def _frame(level: int) -> np.ndarray:
    frame = np.full((24, 24, 3), level, np.uint8)
    cv2.circle(frame, (12, 12), 2 + level // 40, (255, 255, 255), -1)
    return frame


def test_streaming_estimate_equals_the_model_on_the_same_window() -> None:
    torch.manual_seed(2)
    config = TINY.with_(frame_rate_hz=5.0)
    net = EngagementNet(config).eval()
    estimator = ModelEstimator(net)
    frames = [_frame(20 * i) for i in range(12)]
    for i, frame in enumerate(frames):  # 10 fps: every other frame is taken at 5 Hz
        estimator.observe(i / 10, frame)
    streamed = estimator.estimate(11 / 10)
    taken = [frames[i] for i in (4, 6, 8, 10)]  # the last window of 4 frames on the 5 Hz grid
    x = normalise(np.stack([resize_frame(f, config) for f in taken])[None], config)
    with torch.inference_mode():
        assert streamed == pytest.approx(float(net(x)[0]), abs=1e-5)


def test_streaming_pads_a_short_window_with_its_first_frame() -> None:
    torch.manual_seed(3)
    net = EngagementNet(TINY).eval()
    estimator = ModelEstimator(net)
    estimator.observe(0.0, _frame(100))
    x = normalise(np.stack([resize_frame(_frame(100), TINY)] * TINY.window)[None], TINY)
    with torch.inference_mode():
        assert estimator.estimate(0.0) == pytest.approx(float(net(x)[0]), abs=1e-5)


def test_streaming_is_unknown_without_recent_frames() -> None:
    estimator = ModelEstimator(EngagementNet(TINY))
    assert estimator.estimate(0.0) is None
    estimator.observe(0.0, _frame(50))
    estimator.observe(0.5, None)
    assert estimator.estimate(0.2) is not None
    assert estimator.estimate(30.0) is None
