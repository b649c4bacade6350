"""Imports run one way: perception -> server -> dashboard, and the runtime stages never need the simulator.

Every module of ``perception``, ``server`` and ``dashboard`` is parsed with ``ast`` (nothing is imported),
every ``import`` / ``from ... import`` in it (at any depth, inside functions too) is resolved to an absolute
module name, and each is checked against the rules below. A failure names the module, the line and the
rule. To tighten a rule, shrink its allow-list.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("perception", "server", "dashboard")

# the runtime stage packages: what `serve` runs on live or recorded data
STAGES = ("perception.detection", "perception.tracking", "perception.pose", "perception.analytics",
          "perception.io", "perception.live", "perception.identity")
# what only tools (simulate, train, bench, eval) need
TOOL_ONLY = ("perception.sim", "perception.evaluation", "perception.tools")
# tool modules (train / bench / eval / CLI) live in perception.tools, outside the stage packages; a module named
# here would be one still inside a stage package that may import TOOL_ONLY (none is left).
KNOWN_TOOL_MODULES: frozenset[str] = frozenset()
# the layer that wires the server together (the commands): the one place in `server` that may import dashboard
SERVER_WIRING = ("server.commands",)


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every import in the file; ``from a import b`` gives a and a.b."""
    name = _module_name(path)
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out: list[tuple[int, str]] = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            out.extend((node.lineno, a.name) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.append((node.lineno, mod))
            out.extend((node.lineno, f"{mod}.{a.name}") for a in node.names if a.name != "*")
    return out


def _within(name: str, prefixes) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def violation(importer: str, imported: str) -> str | None:
    """The rule that ``importer`` importing ``imported`` breaks, or None."""
    if _within(importer, ("perception",)) and _within(imported, ("server", "dashboard")):
        return "perception imports nothing from server or dashboard"
    if _within(importer, ("server",)) and _within(imported, ("dashboard",)) and not _within(importer, SERVER_WIRING):
        return f"server imports dashboard only in its wiring layer {SERVER_WIRING}"
    if (_within(importer, STAGES) and _within(imported, TOOL_ONLY) and importer not in KNOWN_TOOL_MODULES):
        return "a runtime stage imports nothing from the simulator or the evaluation (tool modules aside)"
    return None


def _modules() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py") if "weights" not in p.parts)


def test_every_import_runs_with_the_flow():
    bad = []
    for path in _modules():
        importer = _module_name(path)
        for line, imported in _imports(path):
            rule = violation(importer, imported)
            if rule:
                bad.append(f"{path.relative_to(ROOT)}:{line}: {importer} imports {imported}: {rule}")
    assert not bad, "imports against the flow:\n" + "\n".join(bad)


def test_known_tool_modules_still_need_their_exemption():
    """Each allow-list entry exists and imports the simulator or the evaluation; otherwise remove it."""
    paths = {_module_name(p): p for p in _modules()}
    stale = [m for m in sorted(KNOWN_TOOL_MODULES)
             if m not in paths or not any(_within(i, TOOL_ONLY) for _, i in _imports(paths[m]))]
    assert not stale, f"remove from KNOWN_TOOL_MODULES (moved, gone or no longer importing {TOOL_ONLY}): {stale}"


@pytest.mark.parametrize("importer, imported, broken", [
    ("perception.analytics.sources", "server.codec", True),
    ("perception.io.wire", "perception.types", False),
    ("server.app", "dashboard.overlay", True),
    ("server.commands.common", "dashboard.overlay", False),
    ("perception.tracking.tracker", "perception.sim.simulator", True),
    ("perception.tools.tracking.benchmark", "perception.sim.simulator", False),
    ("perception.pose.estimator", "perception.evaluation.pose", True),
    ("perception.tracking.tracker", "perception.simulator_x", False),  # matched by package, not by string
    ("perception.sim.cli", "perception.evaluation.hota", False),
])
def test_rules(importer, imported, broken):
    assert (violation(importer, imported) is not None) == broken


def test_relative_imports_are_resolved(tmp_path, monkeypatch):
    pkg = tmp_path / "perception" / "tracking"
    pkg.mkdir(parents=True)
    (pkg / "__init__.py").write_text("from . import x\n")
    (pkg / "mod.py").write_text("def f():\n    from ..sim import scene\n    from .config import C\n")
    monkeypatch.setitem(globals(), "ROOT", tmp_path)
    assert ("perception.sim.scene" in {m for _, m in _imports(pkg / "mod.py")})
    assert ("perception.tracking.config.C" in {m for _, m in _imports(pkg / "mod.py")})
    assert ("perception.tracking.x" in {m for _, m in _imports(pkg / "__init__.py")})
