"""Where the models run and with how many threads: ``--device cpu|cuda|auto`` and ``--threads``.

The command-line layer resolves both once (``apply``): the device becomes a ``torch.device`` passed down
to the classes that own a network (``Pipeline`` -> detector, tracker's re-id encoder, pose models), and
the thread count is set once with ``torch.set_num_threads``; library code sets no thread count of its own.
``auto`` is ``cuda`` when ``torch.cuda.is_available()``, else ``cpu``.
"""

from __future__ import annotations

import argparse

from perception.errors import ConfigError, CourtsideError

__all__ = ["DeviceError", "DEVICES", "add_device_arguments", "resolve_device", "set_threads", "apply"]

DEVICES = ("cpu", "cuda", "auto")


class DeviceError(ConfigError):
    """A ``--device`` that cannot be used here (one line: ``--device: why``)."""

    def __init__(self, reason: str):
        CourtsideError.__init__(self, f"--device: {reason}")
        self.field, self.reason = "--device", reason


def add_device_arguments(parser: argparse.ArgumentParser, *, threads_default: int | None = None) -> None:
    """``--device`` and ``--threads`` (the command's run calls ``apply(args)``)."""
    parser.add_argument("--device", default="cpu", choices=DEVICES,
                        help="where the networks run: cpu, cuda, or auto (cuda when available) (default cpu)")
    parser.add_argument("--threads", type=_threads, default=threads_default, metavar="N",
                        help="torch CPU threads, set once for the whole run (default: "
                             + (str(threads_default) if threads_default else "the config's pose.threads, 1") + ")")


def _threads(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 1 <= n <= 1024:
        raise argparse.ArgumentTypeError(f"{n} is outside [1, 1024]")
    return n


def resolve_device(name: str | None):
    """The ``torch.device`` of ``name`` (cpu, cuda, cuda:N or auto).

    Raises: DeviceError (a ConfigError) naming ``--device`` when CUDA is asked for and this torch has none, or the name is unknown.
    """
    import torch

    name = (name or "cpu").strip().lower()
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cpu":
        return torch.device("cpu")
    if name == "cuda" or name.startswith("cuda:"):
        if not torch.cuda.is_available():
            raise DeviceError(f"'{name}' asked for, but this torch build sees no CUDA device "
                              f"(torch {torch.__version__}; install the CUDA build, see README)")
        try:
            return torch.device(name)
        except RuntimeError:
            raise DeviceError(f"'{name}' is not a device name") from None
    raise DeviceError(f"must be one of {', '.join(DEVICES)}, got '{name}'")


def set_threads(n: int) -> None:
    """Set the CPU thread count of torch and of the compiled kernels' parallel loops (once, from the command
    line layer).

    numba's pool size is ``NUMBA_NUM_THREADS``, read when numba is first imported, and the default of every
    thread that calls a kernel (``numba.set_num_threads`` holds for the calling thread only): before the
    import it is set in the environment, so worker threads (a server's source thread, the pipeline's pose
    thread) use it too; after it, the calling thread's count is set, at most the pool's size. The two counts
    are kept equal: numba's OpenMP launches set the calling thread's OpenMP thread count, which torch's CPU
    operators then use. numpy's and scipy's BLAS get the same count (``_set_blas_threads``).
    """
    import os
    import sys

    n = max(1, int(n))
    if n > 1 and "torch" not in sys.modules:  # read when OpenMP loads: idle threads sleep, not spin
        os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import torch

    torch.set_num_threads(n)
    _set_blas_threads(n)
    if "numba" not in sys.modules:
        os.environ["NUMBA_NUM_THREADS"] = str(n)
        return
    import numba

    numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))


def _set_blas_threads(n: int) -> None:
    """numpy's and scipy's BLAS (OpenBLAS) threads: the libraries loaded now through threadpoolctl, those loaded
    later through ``OPENBLAS_NUM_THREADS``. Left to itself OpenBLAS runs a thread per core whose workers spin
    between calls: on a busy 2-core machine one 80 x 80 ``eigh`` then took 55 ms of CPU against 0.8 ms on one
    thread, with the same floats."""
    import os

    os.environ.setdefault("OPENBLAS_NUM_THREADS", str(n))
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # an install without it: the environment variable alone (libraries loaded later)
        return
    threadpool_limits(limits=n, user_api="blas")


def apply(args: argparse.Namespace, config_threads: int | None = None):
    """Resolve ``args.device`` and set the thread count (``args.threads``, else ``config_threads``, else 1);
    returns the torch.device."""
    device = resolve_device(getattr(args, "device", "cpu"))
    threads = getattr(args, "threads", None) or config_threads or 1
    set_threads(threads)
    return device
