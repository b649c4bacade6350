"""Helpers shared by the headless-Chromium tests: stopping a server process, keeping screenshots."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path


def stop(proc: subprocess.Popen) -> None:
    """Terminate a server started by a test; kill it when it does not end in 15 s."""
    proc.terminate()
    try:
        proc.wait(15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait(5)


def save_screenshot(drv, tmp: Path, name: str) -> Path:
    """The page's screenshot as ``tmp / name``; also copied into $COURTSIDE_SAVE_SCREENSHOTS when set."""
    path = tmp / name
    drv.save_screenshot(str(path))
    keep = os.environ.get("COURTSIDE_SAVE_SCREENSHOTS")
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        shutil.copy(path, Path(keep) / name)
    return path
