"""infer on recordings whose shell or DEM is not the library's, on DEM runs (slow: a 6-run
2D library of a 0.6 m mill, 2 s recorded; the other shell's sound of one of its
simulations; three seeds of a charge with another friction)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from io_helpers import true_bank_file

from millacoustic import schema
from millacoustic.inverse.library import (
    build_library,
    library_run,
    load_runs,
    run_features,
    run_name,
)
from millacoustic.inverse.model import LibraryModel

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
FS = 8000.0
OVER = ["mill.diameter_m=0.6", "simulation.duration_s=2.0", "simulation.settle_s=0.3"]
KEYS = ("filling", "toe_deg", "shoulder_deg", "power_w")


def _bank(path, damping):
    return true_bank_file(path, damping, fs=FS)


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """Fillings 0.25/0.30/0.35 x speeds 0.65/0.75 of critical, one seed, friction 0.5."""
    d = tmp_path_factory.mktemp("shell")
    bank = _bank(d / "bank.h5", 0.10)
    kw = dict(fillings=[0.25, 0.30, 0.35], speed_fractions=[0.65, 0.75], seeds=1)
    build_library(
        PAPER,
        d / "lib",
        bank=bank,
        overrides=OVER,
        profile="config",
        progress=False,
        sims=d / "sims",
        workers=2,
        **kw,
    )
    return d, bank, LibraryModel(load_runs(d / "lib"))


@pytest.mark.slow  # six short DEM runs
def test_a_recording_heard_through_another_shell_is_outside_with_a_sigma_that_covers(library):
    d, _, model = library
    other = _bank(d / "other.h5", 0.03)
    # one of the library's own simulations (its truth exact), heard through the other shell
    out = d / "other" / run_name(0.30, 0.75, 0)
    out.parent.mkdir()
    library_run(str(PAPER), OVER, str(other), str(out), 0.30, 0.75, 0, str(d / "sims"))
    rec = schema.read_lab(out)
    a = model.assess(run_features(rec))
    assert a.reasons, "heard through another shell, the recording must lie outside"
    for k in KEYS:
        p = a.predictions[k]
        assert abs(p.value - rec.attrs[k]) < 2.0 * p.sigma, (k, p, rec.attrs[k], a.reasons)


@pytest.mark.slow  # three more short DEM runs
def test_recordings_of_another_friction_get_sigmas_that_cover_their_errors(library):
    d, bank, model = library
    z = {k: [] for k in KEYS}
    for seed in (7, 8, 9):  # friction 0.85 where the library has 0.5
        out = d / "friction" / f"seed{seed}.h5"
        out.parent.mkdir(exist_ok=True)
        over = [*OVER, "contact.friction=0.85"]
        library_run(str(PAPER), over, str(bank), str(out), 0.30, 0.70, seed)
        rec = schema.read_lab(out)
        a = model.assess(run_features(rec))
        for k in KEYS:
            p = a.predictions[k]
            z[k].append((p.value - rec.attrs[k]) / p.sigma)
    for k in KEYS:
        assert np.sqrt(np.mean(np.square(z[k]))) < 1.5, (k, z)
