"""The code-size budget: no function over 60 lines (numba kernels aside), no module over 500 lines, and ruff's
complexity check (C901, max 15, set in pyproject.toml) clean over the whole tree."""

from __future__ import annotations

import ast
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("perception", "server", "dashboard", "proto", "scripts")
MAX_FUNCTION, MAX_MODULE = 60, 500


def _sources() -> list[Path]:
    return sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")
                  if "_pb2" not in p.name and "weights" not in p.parts)


def _compiled(node: ast.AST) -> bool:
    """A numba kernel: decorated with something named ``*jit*`` (``perception.jit.jit``, ``numba.njit``)."""
    return any("jit" in ast.unparse(d) for d in getattr(node, "decorator_list", []))


def test_no_function_over_60_lines():
    long = []
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and not _compiled(node):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno}: {node.name} ({n} lines)")
    assert not long, "functions over 60 lines:\n" + "\n".join(long)


def test_no_module_over_500_lines():
    big = [f"{p.relative_to(ROOT)} ({n} lines)" for p in _sources() if (n := p.read_text().count("\n")) > MAX_MODULE]
    assert not big, "modules over 500 lines:\n" + "\n".join(big)


def test_ruff_complexity_budget():
    ruff = shutil.which("ruff", path=str(Path(sys.executable).parent)) or shutil.which("ruff")
    if ruff is None:
        pytest.fail("ruff is not installed (it is in the [test] extra)")
    out = subprocess.run([ruff, "check", "--select", "C901", *PACKAGES], cwd=ROOT, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout[-3000:]


def test_the_budget_catches_a_long_function(tmp_path):
    body = "\n".join(f"    x{i} = {i}" for i in range(MAX_FUNCTION))
    tree = ast.parse(f"def f():\n{body}\n")
    node = tree.body[0]
    assert node.end_lineno - node.lineno + 1 > MAX_FUNCTION and not _compiled(node)
    assert _compiled(ast.parse(f"@jit\ndef g():\n{body}\n").body[0])
