"""One progress bar for every long command (tqdm), on stderr only.

stdout stays for results (``--json`` output is never mixed with progress). The bar is shown only when
stderr is a terminal; it is off in pipes, logs and tests, when the caller passes ``quiet=True``, or when
``COURTSIDE_PROGRESS=0`` is set.

    for frame in progress(frames, desc="simulate", unit="frame"):
        ...
    with progress(total=n, desc="train pose", unit="step") as bar:
        bar.update(1)
        bar.set_postfix_str("loss 0.42")
"""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable

from tqdm import tqdm

__all__ = ["progress", "progress_enabled"]


def progress_enabled(quiet: bool = False) -> bool:
    """Whether a bar would be drawn: stderr is a terminal, and neither ``quiet`` nor COURTSIDE_PROGRESS=0."""
    if quiet or os.environ.get("COURTSIDE_PROGRESS", "1") == "0":
        return False
    return bool(getattr(sys.stderr, "isatty", lambda: False)())


def progress(iterable: Iterable | None = None, *, total: int | None = None, desc: str = "", unit: str = "it",
             initial: int = 0, quiet: bool = False) -> tqdm:
    """A tqdm bar on stderr (a no-op bar when ``progress_enabled(quiet)`` is False); iterate it or ``update`` it.
    Print messages while it runs with ``bar.write(text, file=sys.stderr)``."""
    return tqdm(iterable, total=total, desc=desc, unit=unit, initial=initial, file=sys.stderr,
                disable=not progress_enabled(quiet), dynamic_ncols=True, leave=True, mininterval=0.25)
