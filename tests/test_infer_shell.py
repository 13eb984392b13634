"""infer on a recording heard through another shell than the library's bank: the DEM runs
(slow: a 6-run 2D library of a 0.6 m mill, 1 s recorded, and the other shell's sound of one
of its simulations)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from millacoustic import schema
from millacoustic.inverse.library import (
    build_library,
    library_run,
    load_runs,
    run_features,
    run_name,
)
from millacoustic.inverse.model import LibraryModel
from millacoustic.lab.shellmodel import ShellModel

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
FS = 8000.0
OVER = ["mill.diameter_m=0.6", "simulation.duration_s=1.0", "simulation.settle_s=0.3"]


def _bank(path, damping):
    phi = np.arange(0.0, 360.0, 5.0)
    ir = ShellModel(lowpass_hz=3000.0, damping_ratio=damping).impulse_response(phi, FS, 800)
    n = phi.size
    q = {"n_hits_used": np.ones(n, int), "n_hits_rejected": np.zeros(n, int)}
    q |= {"snr_db": np.full(n, 40.0), "validation_error": np.zeros(n)}
    schema.write_bank(path, ir, phi, np.array([20.0, 3000.0]), FS, quality=q)
    return path


@pytest.mark.slow  # six short DEM runs
def test_a_recording_heard_through_another_shell_is_outside_with_a_sigma_that_covers(tmp_path):
    bank, other = _bank(tmp_path / "bank.h5", 0.10), _bank(tmp_path / "other.h5", 0.03)
    sims = tmp_path / "sims"
    kw = dict(fillings=[0.25, 0.30, 0.35], speed_fractions=[0.6, 0.8], seeds=1)
    build_library(
        PAPER,
        tmp_path / "lib",
        bank=bank,
        overrides=OVER,
        profile="config",
        progress=False,
        sims=sims,
        workers=2,
        **kw,
    )
    model = LibraryModel(load_runs(tmp_path / "lib"))
    # one of the library's own simulations (its truth exact), heard through the other shell
    out = tmp_path / "other" / run_name(0.30, 0.8, 0)
    out.parent.mkdir()
    library_run(str(PAPER), OVER, str(other), str(out), 0.30, 0.8, 0, str(sims))
    rec = schema.read_lab(out)
    a = model.assess(run_features(rec))
    assert a.reasons, "heard through another shell, the recording must lie outside"
    for k in ("filling", "toe_deg", "shoulder_deg", "power_w"):
        p = a.predictions[k]
        assert abs(p.value - rec.attrs[k]) < 2.0 * p.sigma, (k, p, rec.attrs[k], a.reasons)
