"""``pose.engine``: the plane U-Nets under ONNX Runtime give torch's results; a bad name is one ConfigError."""

import numpy as np
import pytest
import torch

from perception.errors import ConfigError
from perception.pose import engine, fused
from perception.pose.config import NetConfig, PoseConfig
from perception.pose.model import PoseModel

needs_ort = pytest.mark.skipif(not engine.have_onnxruntime(), reason="onnxruntime / onnx are not installed")


def _model(mode: str = "both") -> PoseModel:
    torch.manual_seed(4)
    model = PoseModel(NetConfig(variant="fast", mode=mode, resolution=8, channels=(8, 8, 8, 8)))
    for p in model.net.parameters():  # non-zero last layers: the planes matter
        torch.nn.init.normal_(p, std=0.1)
    for m in model.net.modules():  # batch norms with statistics of their own
        if isinstance(m, torch.nn.BatchNorm2d):
            m.running_mean.uniform_(-0.5, 0.5)
            m.running_var.uniform_(0.5, 2.0)
    model.net.eval()
    return model


def test_a_bad_engine_name_names_the_key():
    with pytest.raises(ConfigError, match="pose.engine") as err:
        engine.resolve_engine("tensorrt")
    assert "torch" in str(err.value) and "onnxruntime" in str(err.value)
    assert engine.resolve_engine("torch") == "torch"


def test_without_the_package_onnxruntime_falls_back_to_torch(monkeypatch):
    monkeypatch.setattr(engine, "have_onnxruntime", lambda: False)
    assert engine.resolve_engine("onnxruntime") == "torch"


def test_the_default_engine_is_onnxruntime():
    assert PoseConfig().engine == "onnxruntime"


@needs_ort
@pytest.mark.skipif(not fused.HAVE_NUMBA, reason="numba is not installed")
@pytest.mark.parametrize("mode", ["both", "points", "heatmaps"])
def test_onnxruntime_gives_the_torch_engines_joints(mode):
    model = _model(mode)
    g = torch.Generator().manual_seed(1)
    centres = torch.randn(5, 3, generator=g)
    with torch.inference_mode():
        for batch in (5, 2, 1):  # one session, any batch size
            occ = (torch.rand(batch, 1, 8, 8, 8, generator=g) > 0.8).float()
            heat = torch.rand(batch, 15, 8, 8, 8, generator=g) ** 4
            model.set_engine("torch")
            ref_j, ref_h = model.forward_fused(occ, heat, centres[:batch])
            model.set_engine("onnxruntime")
            j, ent = model.forward_fused(occ, heat, centres[:batch])
            np.testing.assert_allclose(j.numpy(), ref_j.numpy(), atol=2e-5)
            np.testing.assert_allclose(ent.numpy(), ref_h.numpy(), atol=5e-4)


@needs_ort
def test_the_sessions_are_made_once_and_again_for_new_weights():
    model = _model()
    model.set_engine("onnxruntime")
    first, channels_last = model._plane_runners()
    assert not channels_last and all(isinstance(r, engine.OrtPlane) for r in first)
    assert model._plane_runners()[0] is first
    x = torch.rand(3, 16, 8, 8)
    with torch.no_grad():
        before = first[0](x)
        model.net.planes[0].e0[0].weight.mul_(2.0)  # a training step changed a weight: exported again
    again = model._plane_runners()[0]
    assert again is not first
    with torch.inference_mode():
        want = model._folded_planes()[0](x)
    np.testing.assert_allclose(again[0](x).numpy(), want.numpy(), atol=1e-5)
    assert not torch.allclose(before, want)


@needs_ort
def test_the_estimator_runs_its_models_on_the_configured_engine(rig):
    from perception.pose.estimator import PoseEstimator

    model = _model()
    PoseEstimator(PoseConfig(engine="onnxruntime"), rig, model)
    assert model.engine == "onnxruntime" and model._engine_nets is not None  # sessions made before any frame
    PoseEstimator(PoseConfig(engine="torch"), rig, model)
    assert model.engine == "torch"
    with pytest.raises(ConfigError, match="pose.engine"):
        PoseEstimator(PoseConfig(engine="gpu"), rig, model)


def test_a_bad_engine_in_a_config_file_is_refused_when_read(tmp_path):
    from perception.config import load_config

    path = tmp_path / "bad.yaml"
    path.write_text("pose:\n  engine: tensorrt\n")
    with pytest.raises(ConfigError, match="pose.engine"):
        load_config(str(path))
    path.write_text("pose:\n  engine: torch\n")
    assert load_config(str(path)).pose.engine == "torch"
