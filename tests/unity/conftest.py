"""Shared fixtures of the Unity client tests: one mono build of Runtime/Core, its tests and the live client."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RUN = REPO / "unity_client" / "Tests" / "run.sh"
MONO_MISSING = shutil.which("mcs") is None or shutil.which("mono") is None
MONO_REASON = "mono is not installed (apt-get install mono-mcs mono-runtime; scripts/system-deps.sh does it in CI)"


@pytest.fixture(scope="session")
def unity_build(tmp_path_factory) -> Path:
    """The folder holding Courtside.Core.dll, CoreTests.exe and LiveClient.exe (built once per session)."""
    if MONO_MISSING:
        pytest.skip(MONO_REASON)
    out = tmp_path_factory.mktemp("unity-build")
    proc = subprocess.run(["bash", str(RUN), "build"], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "COURTSIDE_UNITY_BUILD": str(out)})
    assert proc.returncode == 0, f"run.sh build failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return out
