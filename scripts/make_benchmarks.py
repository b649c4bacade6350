"""Assemble BENCHMARKS.md from the per-area result pages in docs/bench/ (each holds its commands).

    python scripts/make_benchmarks.py
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDER = ["simulate", "simulator-motion", "io", "detection", "tracking", "reid", "pose", "pose2d", "pipeline", "analytics", "stream",
         "unity", "dashboard"]
HEADER = """# Benchmarks

Every figure here was measured by the command printed beside it, on this project's development machine:
a 2-core x86-64 VM (AMD EPYC), 24 GiB, CPU only (no GPU was lent to this task). Most runs were made while
other jobs shared the two cores (load average 8-20), so wall-clock figures are pessimistic; where a page gives
CPU time as well, that is the better guide to an idle machine. Rerun a command to check a figure.

The per-area pages (the source of this file) are in `docs/bench/`; `python scripts/make_benchmarks.py`
rebuilds this file from them.

"""


def main() -> None:
    pages = sorted((ROOT / "docs" / "bench").glob("*.md"), key=lambda p: (
        ORDER.index(p.stem) if p.stem in ORDER else len(ORDER), p.stem))
    parts = [HEADER]
    for page in pages:
        text = page.read_text().strip()
        # demote the page's headings by one level so the file has a single top heading
        out, fenced = [], False
        for line in text.splitlines():
            if line.startswith("```"):
                fenced = not fenced
            out.append("#" + line if line.startswith("#") and not fenced else line)
        text = "\n".join(out)
        parts.append(text + "\n")
    (ROOT / "BENCHMARKS.md").write_text("\n".join(parts))
    print(f"BENCHMARKS.md: {len(pages)} pages")


if __name__ == "__main__":
    main()
