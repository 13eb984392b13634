"""The benchmark report's writer: it never overwrites a hand-annotated record."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
run_all = importlib.import_module("benchmarks.run_all")


def test_refuses_hand_edited_section(tmp_path, capsys):
    parts = tmp_path / "benchmarks"
    parts.mkdir()
    notes = "## compare\n\nmeasured by hand on 2026-12-19, and what it means\n"
    (parts / "compare.md").write_text(notes)
    rc = run_all.main(["--only", "compare", "--out", str(tmp_path / "benchmarks.md")])
    assert rc == 2
    assert (parts / "compare.md").read_text() == notes
    assert not (tmp_path / "benchmarks.md").exists()
    err = capsys.readouterr().err
    assert "compare.md" in err and "--force" in err and "bench-out" in err


def test_hand_edited_finds_only_unmarked(tmp_path):
    (tmp_path / "dem.md").write_text(f"{run_all.MARK}\n## DEM\n")
    (tmp_path / "synth.md").write_text("## synth\n")
    assert run_all.hand_edited(tmp_path, ["dem", "synth", "io"]) == [tmp_path / "synth.md"]


def test_assemble_strips_the_mark(tmp_path):
    parts = tmp_path / "benchmarks"
    parts.mkdir()
    (parts / "io.md").write_text(f"{run_all.MARK}\n## I/O\n\nno table here\n")
    run_all.assemble(tmp_path / "benchmarks.md")
    text = (tmp_path / "benchmarks.md").read_text()
    assert "## I/O" in text and run_all.MARK not in text
    assert "bench-out/benchmarks.md" in text
