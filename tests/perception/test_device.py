"""--device / --threads: resolved once by the command line, passed down to the model-owning classes."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from perception.device import DeviceError, resolve_device
from perception.errors import ConfigError


def test_auto_is_cuda_only_when_available():
    want = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == want
    assert resolve_device("cpu") == torch.device("cpu") and resolve_device(None).type == "cpu"


def test_cuda_without_cuda_is_one_clear_error(monkeypatch):
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert resolve_device("auto").type == "cpu"
    for name in ("cuda", "cuda:1"):
        with pytest.raises(DeviceError) as exc:
            resolve_device(name)
        assert isinstance(exc.value, ConfigError) and str(exc.value).startswith("--device: ")
        assert "\n" not in str(exc.value)
    with pytest.raises(DeviceError, match="must be one of"):
        resolve_device("tpu")


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
def test_cli_device_cuda_without_cuda_exits_with_one_line():
    res = subprocess.run([sys.executable, "-m", "perception.cli", "bench", "pipeline", "--device", "cuda",
                          "--frames", "1", "--warmup", "0"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 1 and "Traceback" not in res.stderr
    lines = [ln for ln in res.stderr.splitlines() if ln.strip()]
    assert lines[-1].startswith("courtside: error: --device: 'cuda' asked for")


def test_models_take_a_device():
    from perception.pose.estimator import shipped_checkpoint
    from perception.pose.model import PoseModel
    from perception.tracking.reid import CnnEncoder

    path = shipped_checkpoint("fast")
    if path is not None:
        m = PoseModel.load(path, torch.device("cpu"))
        assert m.device.type == "cpu" and next(m.net.parameters()).device.type == "cpu"
    enc = CnnEncoder.load(None, device="cpu")
    feats = enc.encode([np.zeros((64, 32, 3), np.uint8)])
    assert feats.shape == (1, enc.dim) and np.isfinite(feats).all()


def test_tracker_hands_its_device_to_the_reid_encoder():
    from perception.tracking.config import TrackingConfig
    from perception.tracking.tracker import Tracker

    t = Tracker(TrackingConfig(encoder="cnn"), None, "basketball", device="cpu")
    assert t.device == "cpu" and t._get_encoder().device == "cpu"


def test_set_threads_sets_numpys_blas_threads_too(monkeypatch):
    threadpoolctl = pytest.importorskip("threadpoolctl")
    from perception.device import set_threads

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    before = threadpoolctl.threadpool_info()  # numpy's BLAS is loaded (imported above)
    torch_before = torch.get_num_threads()
    numba = sys.modules.get("numba")
    numba_before = numba.get_num_threads() if numba else None
    try:
        set_threads(1)
        blas = [i for i in threadpoolctl.threadpool_info() if i["user_api"] == "blas"]
        assert blas and all(i["num_threads"] == 1 for i in blas)
        assert os.environ["OPENBLAS_NUM_THREADS"] == "1"  # a BLAS loaded later reads it
    finally:
        threadpoolctl.threadpool_limits(limits={i["prefix"]: i["num_threads"] for i in before})
        torch.set_num_threads(torch_before)
        if numba is not None:
            numba.set_num_threads(numba_before)
