"""Write the Unity .meta file of every asset in the package (unity_client/), with stable GUIDs.

A package installed from git or a registry is immutable: Unity ignores assets that have no .meta file there,
so the package ships them. GUIDs are the MD5 of "courtside-unity:" + the asset's path inside the package, so
they never change between runs. Unity skips names ending in "~" or starting with ".", and so does this script.

    python unity_client/Tests/make_meta.py           # write missing / stale .meta files, remove orphans
    python unity_client/Tests/make_meta.py --check   # exit 1 when one is missing, stale or orphaned
"""

from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1]

_TAIL = "  externalObjects: {}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n"
_IMPORTERS = {
    ".cs": "MonoImporter:\n  externalObjects: {}\n  serializedVersion: 2\n  defaultReferences: []\n  executionOrder: 0\n"
           "  icon: {instanceID: 0}\n  userData: \n  assetBundleName: \n  assetBundleVariant: \n",
    ".asmdef": "AssemblyDefinitionImporter:\n" + _TAIL,
    ".txt": "TextScriptImporter:\n" + _TAIL,
    ".md": "TextScriptImporter:\n" + _TAIL,
    ".xml": "TextScriptImporter:\n" + _TAIL,
}


def _ignored(rel: Path) -> bool:
    return any(p.endswith("~") or p.startswith(".") or p == "__pycache__" for p in rel.parts)


def guid(rel: str) -> str:
    """The stable GUID of a package-relative path."""
    return hashlib.md5(("courtside-unity:" + rel).encode()).hexdigest()


def meta_text(path: Path) -> str:
    """The .meta content Unity expects for ``path`` (a file or folder inside the package)."""
    rel = path.relative_to(PACKAGE).as_posix()
    head = f"fileFormatVersion: 2\nguid: {guid(rel)}\n"
    if path.is_dir():
        return head + "folderAsset: yes\nDefaultImporter:\n" + _TAIL
    if path.name == "package.json":
        return head + "PackageManifestImporter:\n" + _TAIL
    return head + _IMPORTERS.get(path.suffix, "DefaultImporter:\n" + _TAIL)


def expected() -> dict[Path, str]:
    """Every .meta path the package should hold and its content."""
    out = {}
    for path in sorted(PACKAGE.rglob("*")):
        rel = path.relative_to(PACKAGE)
        if _ignored(rel) or path.suffix == ".meta":
            continue
        out[path.with_name(path.name + ".meta")] = meta_text(path)
    return out


def problems() -> tuple[list[Path], list[Path]]:
    """(missing or stale .meta files, orphaned .meta files)."""
    want = expected()
    bad = [p for p, text in want.items() if not p.exists() or p.read_text() != text]
    orphans = [p for p in PACKAGE.rglob("*.meta") if not _ignored(p.relative_to(PACKAGE)) and p not in want]
    return bad, orphans


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description="write (or --check) the Unity .meta files of unity_client/")
    parser.add_argument("--check", action="store_true", help="exit 1 when a .meta file is missing, stale or orphaned")
    args = parser.parse_args(argv)
    bad, orphans = problems()
    if args.check:
        for p in bad + orphans:
            print(f"{'orphaned' if p in orphans else 'missing or stale'}: {p}", file=sys.stderr)
        print(f"{len(expected())} .meta files, {len(bad)} missing or stale, {len(orphans)} orphaned")
        return 1 if bad or orphans else 0
    want = expected()
    for p in bad:
        p.write_text(want[p])
    for p in orphans:
        p.unlink()
    print(f"wrote {len(bad)} .meta files, removed {len(orphans)} orphans ({len(want)} in all)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
