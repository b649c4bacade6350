"""The Unity package's layout: manifest, assembly definitions, .meta files, docs."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
PKG = REPO / "unity_client"


def _make_meta():
    spec = importlib.util.spec_from_file_location("unity_make_meta", PKG / "Tests" / "make_meta.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_package_manifest():
    manifest = json.loads((PKG / "package.json").read_text())
    assert manifest["name"] == "com.courtside.client"
    assert manifest["unity"] == "2022.3"
    for sample in manifest["samples"]:
        assert (PKG / sample["path"]).is_dir(), sample["path"]
    assert (PKG / "Documentation~" / "index.md").exists()


def test_assembly_definitions():
    asm = {p.name: json.loads(p.read_text()) for p in PKG.rglob("*.asmdef")}
    core = asm["Courtside.Core.asmdef"]
    assert core["noEngineReferences"] is True and core["references"] == []
    assert "Courtside.Core" in asm["Courtside.Runtime.asmdef"]["references"]
    assert asm["Courtside.Editor.asmdef"]["includePlatforms"] == ["Editor"]
    # the mono-only test runner must never compile inside Unity
    assert asm["Courtside.Core.Tests.asmdef"]["defineConstraints"] == ["COURTSIDE_MONO_TESTS"]
    names = [a["name"] for a in asm.values()]
    assert len(names) == len(set(names))


def test_meta_files_are_complete_and_stable():
    mod = _make_meta()
    bad, orphans = mod.problems()
    assert not bad and not orphans, f"run `python unity_client/Tests/make_meta.py`: {bad[:5]} {orphans[:5]}"
    guids = [line.split()[1] for p in PKG.rglob("*.meta") for line in p.read_text().splitlines()
             if line.startswith("guid:")]
    assert len(guids) == len(set(guids)) and len(guids) > 50
    assert mod.guid("Runtime/Core/Vec3.cs") == mod.guid("Runtime/Core/Vec3.cs") != mod.guid("Runtime/Core/Quat.cs")
