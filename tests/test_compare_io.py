"""compare: files in and out (signal files, WAV), compare.json / compare.h5, figures, CLI."""

from __future__ import annotations

import json

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from io_helpers import mill_signal
from numpy.testing import assert_allclose
from scipy.io import wavfile
from synthetic import mill_like_pressure

from millacoustic import schema
from millacoustic.analysis import add_buzzer
from millacoustic.analysis.stage import FIGURES, compare
from millacoustic.cli import main
from millacoustic.errors import OutputExistsError, ParameterError, SchemaError

FS = 4000.0
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _write(path, p, *, stage="synth", attrs=None, t0_s=5.0, mics=(7.5,)):
    return mill_signal(path, p, FS, stage=stage, attrs=attrs, t0_s=t0_s, mics=mics)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """A simulated-like file (2.44 s) and a recording (2.50 s) with a buzzer, compared once."""
    d = tmp_path_factory.mktemp("cmp")
    g = np.random.default_rng(7)
    sim = _write(
        d / "sim.h5", mill_like_pressure(g, duration_s=30, sample_rate_hz=FS, period_s=2.44)
    )
    meas = mill_like_pressure(g, duration_s=30, sample_rate_hz=FS, period_s=2.50)
    meas = add_buzzer(
        meas,
        FS,
        pass_times_s=0.3 + 2.5 * np.arange(12),
        freq_hz=1500.0,
        duration_s=0.1,
        amplitude_pa=3.0,
    )
    rec = _write(
        d / "lab.h5", meas, stage="recording", attrs={"buzzer_hz": 1500.0, "buzzer_duration_s": 0.1}
    )
    summary = compare(sim, rec, d / "out")
    return d, sim, rec, summary


def test_summary_numbers(pair):
    _, _, _, s = pair
    assert_allclose(s["period_a_s"], 2.44, rtol=1e-3)
    assert_allclose(s["period_b_s"], 2.50, rtol=1e-3)
    assert_allclose(s["period_discrepancy"], 2.44 / 2.50 - 1, atol=1e-3)
    assert_allclose([s["lifter_order_a"], s["lifter_order_b"]], 12, atol=0.1)
    assert s["spectral_correlation"] > 0.9


def test_compare_json_has_the_contract_keys(pair):
    d = pair[0]
    doc = json.loads((d / "out" / "compare.json").read_text())
    schema.validate_compare_json(doc)
    for k in ("a", "b"):
        assert len(doc[k]["harmonics"]) == 24
        assert doc[k]["confidence"] > 0.99
        assert doc[k]["period_uncertainty_s"] > 0
    assert doc["a"]["name"] == "sim" and doc["b"]["name"] == "lab"
    assert doc["b"]["buzzer"]["n_passes"] == 12
    assert_allclose(doc["b"]["buzzer"]["period_s"], 2.5, rtol=1e-4)
    assert doc["b"]["angle_reference"] == "buzzer"
    assert doc["a"]["angle_reference"] == "nominal"
    # provenance: the inputs by hash, the software by version
    assert doc["a"]["sha256"] == schema.sha256_file(d / "sim.h5")
    assert doc["b"]["sha256"] == schema.sha256_file(doc["b"]["path"])
    assert "numpy" in doc["versions"] and doc["created"].endswith("+00:00")


def test_validate_compare_json_names_a_missing_key(pair):
    doc = json.loads((pair[0] / "out" / "compare.json").read_text())
    del doc["b"]["lifter_order"]
    with pytest.raises(SchemaError, match=r"b\.lifter_order"):
        schema.validate_compare_json(doc, "x.json")
    del doc["spectral_correlation"]
    doc["b"]["lifter_order"] = 12.0
    with pytest.raises(SchemaError, match="spectral_correlation"):
        schema.validate_compare_json(doc, "x.json")


def test_compare_h5_layout_and_provenance(pair):
    d, sim, rec, _ = pair
    with h5py.File(d / "out" / "compare.h5", "r") as f:
        assert f.attrs["stage"] == "compare"
        assert bool(f.attrs["complete"])
        inputs = json.loads(f.attrs["inputs"])
        assert inputs == {"sim.h5": schema.sha256_file(sim), "lab.h5": schema.sha256_file(rec)}
        for g in ("a", "b"):
            for spec in schema.COMPARE_SIGNAL.values():
                schema.check_dataset(f[g], spec, "compare.h5")
            env = f[g]["power/envelope_max_norm"][()]
            assert_allclose(env.max(), 1.0)
        assert "buzzer/pass_times_s" in f["b"]
        assert f["pair/order"].shape == f["pair/a_db"].shape


def test_figures_are_written_and_non_empty(pair):
    d = pair[0]
    for name in FIGURES.values():
        data = (d / "out" / name).read_bytes()
        assert data[:8] == PNG_MAGIC
        assert len(data) > 10_000
    assert not list((d / "out").glob(".*part"))  # no temporary files left


def test_refuses_an_existing_output_without_force(pair):
    d, sim, rec, _ = pair
    before = (d / "out" / "compare.json").read_bytes()
    with pytest.raises(OutputExistsError, match="--force"):
        compare(sim, rec, d / "out")
    assert (d / "out" / "compare.json").read_bytes() == before


def test_force_overwrites_and_identical_inputs_agree(pair, tmp_path):
    d, sim, _, _ = pair
    out = tmp_path / "new" / "deeper"
    s = compare(sim, sim, out, figures=False)
    assert_allclose(s["period_discrepancy"], 0.0, atol=1e-12)
    assert_allclose(s["spectral_correlation"], 1.0)
    s2 = compare(sim, sim, out, force=True, figures=False)
    assert s2 == s


def test_wav_inputs_need_the_mill_speed_and_lifters(tmp_path, rng):
    p = mill_like_pressure(rng, duration_s=20, sample_rate_hz=FS, period_s=2.5)
    pcm = np.round(p / np.abs(p).max() * 20000).astype(np.int16)
    wav = tmp_path / "rec.wav"
    wavfile.write(wav, int(FS), np.column_stack([pcm, pcm // 2]))
    with pytest.raises(ParameterError, match="--a-speed-rpm and --a-lifters"):
        compare(wav, wav, tmp_path / "o1")
    with pytest.raises(ParameterError, match="--a-lifters"):
        compare(wav, wav, tmp_path / "o1", mill_speed_rpm=24)
    s = compare(wav, wav, tmp_path / "o2", mill_speed_rpm=24, lifter_count=12, mic=1, figures=False)
    assert_allclose(s["period_a_s"], 2.5, rtol=1e-3)
    with pytest.raises(SchemaError, match="--mic 2"):
        compare(wav, wav, tmp_path / "o3", mill_speed_rpm=24, lifter_count=12, mic=2)


def test_bad_inputs_name_the_file(tmp_path, rng):
    short = _write(tmp_path / "short.h5", rng.standard_normal(int(3 * FS)))
    with pytest.raises(ParameterError, match=r"short\.h5.*revolutions"):
        compare(short, short, tmp_path / "o")
    nan = _write(tmp_path / "nan.h5", rng.standard_normal(int(10 * FS)))
    with h5py.File(nan, "a") as f:  # the writer refuses NaN (tests/test_safety.py)
        f["signal/pressure_pa"][0, 10] = np.nan
    with pytest.raises(SchemaError, match=r"nan\.h5.*NaN"):
        compare(nan, nan, tmp_path / "o")
    const = _write(tmp_path / "const.h5", np.full(int(10 * FS), 0.5))
    with pytest.raises(ParameterError, match=r"const\.h5.*constant"):
        compare(const, const, tmp_path / "o")
    two = _write(tmp_path / "two.h5", rng.standard_normal((2, int(10 * FS))), mics=(0, 90))
    with pytest.raises(ParameterError, match="microphone 5 is out of range.*--a-mic"):
        compare(two, two, tmp_path / "o", mic=5)
    assert not (tmp_path / "o" / "compare.json").exists()


def test_cli_runs_and_reports(pair, tmp_path):
    _, sim, rec, _ = pair
    r = CliRunner().invoke(
        main, ["compare", str(sim), str(rec), "-o", str(tmp_path / "c"), "--no-figures"]
    )
    assert r.exit_code == 0, r.output
    assert "period_a_s: 2.44" in r.output
    assert (tmp_path / "c" / "compare.json").exists()
    r2 = CliRunner().invoke(main, ["compare", str(sim), str(rec), "-o", str(tmp_path / "c")])
    assert r2.exit_code != 0
    assert "--force" in r2.output


def test_cli_one_line_error_for_a_missing_file(tmp_path):
    r = CliRunner().invoke(
        main, ["compare", str(tmp_path / "nope.h5"), "x.h5", "-o", str(tmp_path / "c")]
    )
    assert r.exit_code == 2
    assert "nope.h5" in r.output and "Traceback" not in r.output


def test_mic_option_picks_the_row(tmp_path):
    g = np.random.default_rng(3)
    rows = [
        mill_like_pressure(g, duration_s=20, sample_rate_hz=FS, period_s=per)
        for per in (2.44, 2.60)
    ]
    two = _write(tmp_path / "two.h5", np.vstack(rows), mics=(7.5, 97.5))
    s0 = compare(two, two, tmp_path / "m0", figures=False)
    s1 = compare(two, two, tmp_path / "m1", mic=1, figures=False)
    assert_allclose(s0["period_a_s"], 2.44, rtol=2e-3)
    assert_allclose(s1["period_a_s"], 2.60, rtol=2e-3)
    doc = json.loads((tmp_path / "m1" / "compare.json").read_text())
    assert doc["a"]["mic"] == 1 and doc["a"]["mic_theta_deg"] == 97.5


def test_a_non_periodic_input_gives_nulls_not_numbers(pair, tmp_path):
    d, sim, _, _ = pair
    noise = _write(tmp_path / "noise.h5", np.random.default_rng(9).standard_normal(int(30 * FS)))
    s = compare(noise, sim, tmp_path / "o")
    assert np.isnan(s["period_a_s"]) and np.isnan(s["period_discrepancy"])
    assert_allclose(s["period_b_s"], 2.44, rtol=1e-3)
    doc = json.loads((tmp_path / "o" / "compare.json").read_text())
    schema.validate_compare_json(doc)
    assert doc["a"]["period_s"] is None and doc["a"]["periodic"] is False
    assert doc["period_discrepancy"] is None
    assert doc["a"]["notes"]
    for name in FIGURES.values():
        assert (tmp_path / "o" / name).read_bytes()[:8] == PNG_MAGIC
