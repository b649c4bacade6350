"""The runtime of the ``fast`` network's three plane U-Nets on the CPU (``pose.engine``).

``torch``: the batch-norm-folded copies (`nets.fold_batch_norms`) in channels-last, oneDNN's convolutions.
``onnxruntime``: each folded U-Net exported once with ``torch.onnx.export`` (in memory, a dynamic batch axis)
and run by ONNX Runtime's CPU provider, all graph optimisations on (its NCHWc convolutions), intra-op threads
= torch's thread count (set once from the command line, `perception.device`), inter-op 1, no spinning. The
outputs agree with torch's to float rounding (~6e-7 on the shipped weights). Measured 1.36x (soccer-16) and
1.68x (basketball-4) faster than torch for the three U-Nets on one thread (docs/bench/history/pipeline.md,
"Session 23 (engine)").

Without the ``onnxruntime`` or ``onnx`` package, ``onnxruntime`` falls back to ``torch`` (`resolve_engine`).

    runners = onnx_planes(folded_nets, resolution)     # three callables: (B, C, R, R) tensor -> (B, 15, R, R)
"""

from __future__ import annotations

import hashlib
import importlib.util
import io
import logging
import warnings

import torch

from perception.errors import ConfigError
from perception.pose.config import ENGINES

__all__ = ["ENGINES", "have_onnxruntime", "resolve_engine", "OrtPlane", "onnx_planes"]

log = logging.getLogger(__name__)
_fallback_noted = False


def have_onnxruntime() -> bool:
    """Whether ONNX Runtime and the ``onnx`` package (the exporter's) are installed."""
    return all(importlib.util.find_spec(m) is not None for m in ("onnxruntime", "onnx"))


def resolve_engine(name: str) -> str:
    """The engine ``pose.engine = name`` runs with: ``name``, or ``torch`` for ``onnxruntime`` when its packages
    are missing (logged once).

    Raises:
        ConfigError: a name not in ``ENGINES``.
    """
    global _fallback_noted
    if name not in ENGINES:
        raise ConfigError("pose.engine", f"must be one of {', '.join(ENGINES)}, got {name!r}")
    if name == "onnxruntime" and not have_onnxruntime():
        if not _fallback_noted:
            log.warning("pose.engine: onnxruntime or onnx is not installed; the plane U-Nets run on torch")
            _fallback_noted = True
        return "torch"
    return name


class OrtPlane:
    """One exported U-Net in an ONNX Runtime session, called like the module: a (B, C, H, W) float32 tensor in,
    its (B, 15, H, W) output out (any batch size)."""

    def __init__(self, net: torch.nn.Module, cin: int, size: int, threads: int | None = None):
        import onnxruntime as ort

        so = ort.SessionOptions()
        so.intra_op_num_threads = max(1, threads or torch.get_num_threads())
        so.inter_op_num_threads = 1
        so.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        so.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        so.add_session_config_entry("session.intra_op.allow_spinning", "0")  # idle threads sleep (shared CPU)
        so.log_severity_level = 3
        self.session = ort.InferenceSession(_export(net, cin, size), so, providers=["CPUExecutionProvider"])

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        return torch.from_numpy(self.session.run(None, {"x": x.contiguous().numpy()})[0])


def _export(net: torch.nn.Module, cin: int, size: int) -> bytes:
    """``net`` as an ONNX model (bytes; input ``x`` (B, cin, size, size), output ``y``, B dynamic)."""
    buf = io.BytesIO()
    with torch.inference_mode(False), torch.no_grad(), warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation notice
        torch.onnx.export(
            net,
            (torch.zeros((2, cin, size, size)),),
            buf,
            dynamo=False,
            input_names=["x"],
            output_names=["y"],
            dynamic_axes={"x": {0: "batch"}, "y": {0: "batch"}},
            opset_version=17,
        )
    return buf.getvalue()


def onnx_planes(nets: list[torch.nn.Module], size: int) -> list[OrtPlane]:
    """ONNX Runtime sessions of the three plane U-Nets (`nets.UNet2d`, e.g. their folded copies) of a network
    of ``size`` voxels a side; a U-Net with the same weights, input shape and thread count as one made before
    in this process (the same checkpoint loaded again) gets the session made then."""
    out = []
    for net in nets:
        cin, threads = net.e0[0].in_channels, torch.get_num_threads()
        key = (_weights_key(net), cin, size, threads)
        if key not in _SESSIONS:
            if len(_SESSIONS) >= _MAX_SESSIONS:
                _SESSIONS.pop(next(iter(_SESSIONS)))
            _SESSIONS[key] = OrtPlane(net, cin, size, threads)
        out.append(_SESSIONS[key])
    return out


_SESSIONS: dict[tuple, OrtPlane] = {}  # onnx_planes' sessions by (weights, input channels, size, threads)
_MAX_SESSIONS = 24


def _weights_key(net: torch.nn.Module) -> str:
    """A digest of every tensor of ``net``'s state (names, shapes, values)."""
    h = hashlib.sha256()
    for name, t in net.state_dict().items():
        h.update(f"{name}{tuple(t.shape)}{t.dtype}".encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()
