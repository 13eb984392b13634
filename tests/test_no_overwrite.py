"""Files of the user's in an output folder are never replaced without --force."""

from __future__ import annotations

from pathlib import Path

import pytest

from millacoustic.errors import OutputExistsError
from millacoustic.series import run_series

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"


@pytest.mark.parametrize("name", ["series.md", "series.png", "series.json"])
def test_series_refuses_a_folder_holding_one_of_its_files(tmp_path, name):
    s = tmp_path / "s.yaml"
    s.write_text(
        f"base: {PAPER}\nseries:\n  speed: {{key: mill.speed_fraction_critical, values: [0.6]}}\n"
    )
    out = tmp_path / "out"
    out.mkdir()
    (out / name).write_text("the user's")
    with pytest.raises(OutputExistsError, match=f"holds {name}.*--force"):
        run_series(s, out)
    assert (out / name).read_text() == "the user's"
    assert [p.name for p in out.iterdir()] == [name]
