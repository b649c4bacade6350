"""Reading a torch checkpoint file, with the errors every model loader gives."""

from __future__ import annotations

from pathlib import Path

from perception.errors import SensorFileError

__all__ = ["load_torch_file"]


def load_torch_file(path: str | Path, *, missing: str, weights_only: bool = True) -> object:
    """``torch.load`` a file onto the CPU.

    Args:
        path: the checkpoint.
        missing: the reason given when there is no such file (e.g. how to make one).
        weights_only: torch's safe loading (tensors and plain containers only).
    Raises:
        SensorFileError: naming the file, when it is missing or torch cannot read it.
    """
    import torch

    p = Path(path)
    if not p.is_file():
        raise SensorFileError(p, missing)
    try:
        return torch.load(p, map_location="cpu", weights_only=weights_only)
    except Exception as exc:  # torch raises many kinds for a bad file
        raise SensorFileError(p, f"not a readable torch checkpoint: {exc}") from None
