"""docs/benchmarks.md is the generated index of docs/benchmarks/*.md, not a second copy."""

from __future__ import annotations

import importlib.util
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_all():
    spec = importlib.util.spec_from_file_location("run_all", ROOT / "benchmarks" / "run_all.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_index_page_is_what_the_generator_writes():
    text = run_all().index_text(ROOT / "docs" / "benchmarks")
    assert (ROOT / "docs" / "benchmarks.md").read_text() == text, (
        "docs/benchmarks.md is stale: run make bench-index"
    )


def test_the_index_links_every_section_and_copies_none(tmp_path):
    ra = run_all()
    parts = tmp_path / "benchmarks"
    parts.mkdir()
    (parts / "synth.md").write_text(
        f"{ra.MARK}\n## synth\n\n### Speed (CPU: all threads)\n\n| a | b |\n|---|---|\n| 1 | 2 |\n"
    )
    text = ra.index_text(parts)
    assert "- [synth](benchmarks/synth.md)" in text
    assert "  - [Speed (CPU: all threads)](benchmarks/synth.md#speed-cpu-all-threads)" in text
    assert "| 1 | 2 |" not in text and ra.MARK not in text
    for f in (ROOT / "docs" / "benchmarks").glob("*.md"):
        assert f"(benchmarks/{f.name})" in (ROOT / "docs" / "benchmarks.md").read_text()
