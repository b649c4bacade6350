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
    assert "MIT License" in (PKG / "LICENSE.md").read_text()
    deps = manifest["dependencies"]
    for module in ("com.unity.modules.animation", "com.unity.modules.imgui", "com.unity.modules.physics",
                   "com.unity.modules.xr", "com.unity.inputsystem", "com.unity.xr.core-utils",
                   "com.unity.xr.arfoundation", "com.unity.xr.openxr", "com.unity.textmeshpro"):
        assert module in deps, module


def test_optional_package_defines_match_the_manifest():
    """Every COURTSIDE_* define the code tests comes from a versionDefine on a package the manifest declares."""
    import re

    manifest = json.loads((PKG / "package.json").read_text())
    declared = set(manifest["dependencies"]) | {"com.unity.ugui"}
    defines = set()
    for asmdef in ("Runtime/Courtside.Runtime.asmdef", "Editor/Courtside.Editor.asmdef"):
        for vd in json.loads((PKG / asmdef).read_text())["versionDefines"]:
            assert vd["name"] in declared, f"{asmdef}: {vd['name']} is not a dependency"
            defines.add(vd["define"])
    used = set()
    for cs in list((PKG / "Runtime").glob("*.cs")) + list((PKG / "Editor").glob("*.cs")):
        used |= set(re.findall(r"#(?:el)?if[^\n]*?(COURTSIDE_[A-Z_]+)", cs.read_text()))
    assert used <= defines, used - defines


def test_assembly_definitions():
    asm = {p.name: json.loads(p.read_text()) for p in PKG.rglob("*.asmdef")}
    core = asm["Courtside.Core.asmdef"]
    assert core["noEngineReferences"] is True and core["references"] == []
    assert "Courtside.Core" in asm["Courtside.Runtime.asmdef"]["references"]
    assert asm["Courtside.Editor.asmdef"]["includePlatforms"] == ["Editor"]
    # the mono-only test runner must never compile inside Unity
    assert asm["Courtside.Core.Tests.asmdef"]["defineConstraints"] == ["COURTSIDE_MONO_TESTS"]
    # Unity Test Framework assemblies: play mode (all platforms) and edit mode (Editor), NUnit, test-only
    for name, platforms in (("Courtside.Runtime.Tests.asmdef", []), ("Courtside.Editor.Tests.asmdef", ["Editor"])):
        a = asm[name]
        assert a["includePlatforms"] == platforms and a["defineConstraints"] == ["UNITY_INCLUDE_TESTS"]
        assert "UnityEngine.TestRunner" in a["references"] and a["precompiledReferences"] == ["nunit.framework.dll"]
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
