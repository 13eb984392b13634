"""The demo's own pieces: the virtual experiment, the report, the series, --timings."""

from __future__ import annotations

import json
import math
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from numpy.testing import assert_allclose

from millacoustic import schema
from millacoustic.analysis.charge import lab_load_profile, toe_and_shoulder
from millacoustic.cli import main
from millacoustic.errors import ConfigError
from millacoustic.lab.experiment import (
    VirtualExperiment,
    buzzer_pass_times,
    make_measured_recording,
)
from millacoustic.report import is_paper_mill, write_report
from millacoustic.series import load_series, run_series

PAPER = Path(__file__).resolve().parents[1] / "configs" / "hosseini2011.yaml"
E2E_DURATION_S = 15.0


@pytest.fixture(scope="module")
def tiny_config(tmp_path_factory) -> Path:
    """The paper's mill with 40 balls, 2D, short: seconds of DEM."""
    data = yaml.safe_load(PAPER.read_text())
    del data["charge"]["filling"]
    data["charge"]["count"] = 40
    data["simulation"].update({"duration_s": 6.0, "settle_s": 1.0})
    p = tmp_path_factory.mktemp("cfg") / "tiny.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


def test_buzzer_pass_times_are_when_the_mic_is_at_the_mark():
    t = buzzer_pass_times(5.0, 10.0, mic_theta_deg=7.5, speed_rpm=24.0, mark_deg=180.0)
    lab = (7.5 + 24.0 * 6.0 * t) % 360.0  # the mic's lab angle at those times
    assert_allclose(lab, 180.0, atol=1e-9)
    assert np.all((t >= 5.0) & (t <= 15.0))
    assert_allclose(np.diff(t), 2.5)  # once per revolution
    assert t.size == 4  # 10 s at 2.5 s per turn, from a phase that puts the first at 6.2 s


def test_virtual_experiment_writes_a_labelled_synthetic_recording(tmp_path, tiny_config):
    vx = VirtualExperiment(dimensions=2, duration_s=6.0, settle_s=1.0, dt_s=1e-4)
    out = tmp_path / "measured.h5"
    s = make_measured_recording(out, config=tiny_config, vx=vx)
    rec = schema.read_signal(out)
    assert rec.attrs["stage"] == "recording" and bool(rec.attrs["synthetic"])
    assert "SYNTHETIC" in rec.attrs["description"]
    assert rec.mill_speed_rpm == vx.nominal_speed_rpm  # the drive's set speed, as a lab has it
    assert rec.attrs["true_speed_rpm"] == vx.true_speed_rpm
    assert rec.sample_rate_hz == vx.sample_rate_hz and rec.lifter_count == 12
    n = rec.pressure_pa.shape[1]
    assert n == round(6.0 * vx.sample_rate_hz) and np.all(np.isfinite(rec.pressure_pa))
    assert (
        s["buzzer_passes"]
        == buzzer_pass_times(1.0, n / vx.sample_rate_hz, 7.5, vx.true_speed_rpm, 180.0).size
    )
    # the buzzer tone is in the recording at the first pass, and not just before it
    p = rec.pressure_pa[0].astype(np.float64)
    t_pass = buzzer_pass_times(1.0, 6.0, 7.5, vx.true_speed_rpm, 180.0)[0] - 1.0
    k = int(t_pass * vx.sample_rate_hz)
    w = int(0.04 * vx.sample_rate_hz)

    def tone(seg):
        f = np.fft.rfftfreq(seg.size, 1 / vx.sample_rate_hz)
        a = np.abs(np.fft.rfft(seg * np.hanning(seg.size)))
        return a[np.argmin(np.abs(f - vx.buzzer_hz))] / np.median(a)

    assert tone(p[k : k + w]) > 10 * tone(p[k - 2 * w : k - w])
    # the leftovers of the run are gone
    assert sorted(x.name for x in tmp_path.iterdir()) == ["measured.h5"]
    with pytest.raises(Exception, match="exists"):
        make_measured_recording(out, config=tiny_config, vx=vx)


def test_only_the_papers_mill_is_called_the_paper_s(tiny_config):
    assert is_paper_mill(yaml.safe_load(PAPER.read_text()))
    assert not is_paper_mill(yaml.safe_load(tiny_config.read_text()))  # 40 balls, no filling
    data = yaml.safe_load(PAPER.read_text())
    data["mill"]["diameter_m"] = 2.0
    assert not is_paper_mill(data)
    assert not is_paper_mill({})


def test_toe_and_shoulder_are_the_ends_of_the_loaded_arc():
    lab = (np.arange(72) + 0.5) * 5.0
    load = np.zeros(72)
    arc = (lab > 300) | (lab < 120)  # from -60 to +120 degrees, through the bottom
    load[arc] = 1.0 + np.cos(np.radians(lab[arc] - 30.0))
    toe, shoulder = toe_and_shoulder(lab, load)
    # smoothed over 10 degrees ([1/4, 1/2, 1/4] on 5-degree bins), the edge bin outside the
    # arc holds v/4, v = 1 + cos(272.5 deg) = 1.0436; the 10 % crossing lies
    # 5 (1 - 0.1 peak / (v / 4)) degrees beyond 297.5 (and 122.5)
    v = 1.0 + math.cos(math.radians(272.5))
    peak = np.max(0.25 * np.roll(load, 1) + 0.5 * load + 0.25 * np.roll(load, -1))
    d = 5.0 * (1.0 - 0.1 * peak / (v / 4))
    assert toe == pytest.approx(-62.5 - d, abs=1e-6)
    assert shoulder == pytest.approx(122.5 + d, abs=1e-6)
    assert all(math.isnan(x) for x in toe_and_shoulder(lab, np.zeros(72)))


def _sim_file(path: Path, load: np.ndarray, fs: float, rpm: float) -> Path:
    with h5py.File(path, "w") as f:
        f.attrs.update(
            {"stage": "simulate", "schema": 1, "mill_speed_rpm": rpm, "lifter_count": 12}
        )
        d = f.create_dataset("shell/load", data=load.astype(np.float32))
        d.attrs.update({"sample_rate_hz": fs, "t0_s": 0.0})
        f["shell/bin_deg"] = (np.arange(load.shape[1]) + 0.5) * 360.0 / load.shape[1]
    return path


def test_lab_load_profile_puts_a_lab_fixed_load_at_its_lab_angle(tmp_path):
    # a load that stays at lab angle 40 degrees while the shell turns under it
    fs, rpm, nb = 100.0, 24.0, 72
    t = np.arange(500) / fs
    bins = (np.arange(nb) + 0.5) * 5.0
    theta = (40.0 - rpm * 6.0 * t) % 360.0  # mill-frame theta under the lab point
    load = np.zeros((t.size, nb))
    load[np.arange(t.size), np.minimum((theta / 5.0).astype(int), nb - 1)] = 10.0
    lab, prof = lab_load_profile(_sim_file(tmp_path / "sim.h5", load, fs, rpm))
    assert abs(lab[np.argmax(prof)] - 40.0) <= 5.0
    assert_allclose(prof.sum(), 10.0, rtol=1e-6)  # the whole load, in one or two lab bins
    assert bins.size == lab.size


def test_report_needs_compare_json(tmp_path):
    with pytest.raises(Exception, match="compare.json: no such file"):
        write_report(
            tmp_path,
            sim=tmp_path / "s.h5",
            bank=tmp_path / "b.h5",
            signal=tmp_path / "x.h5",
            measured=tmp_path / "m.h5",
            compare_dir=tmp_path / "cmp",
        )


def test_series_file_errors(tmp_path):
    p = tmp_path / "s.yaml"
    p.write_text("base: x.yaml\nseries: {speed: {key: mill.speed_rpm}}\n")
    with pytest.raises(ConfigError, match="series 'speed' needs 'key' and a non-empty list"):
        load_series(p)
    p.write_text("base: x.yaml\nserie: {}\n")
    with pytest.raises(ConfigError, match="expected keys 'base', 'series'"):
        load_series(p)


def test_series_runs_and_validates_every_config_first(tmp_path, tiny_config):
    p = tmp_path / "s.yaml"
    p.write_text(
        yaml.safe_dump(
            {
                "base": str(tiny_config),
                "overrides": ["simulation.duration_s=0.5", "simulation.settle_s=0.5"],
                "series": {"speed": {"key": "mill.speed_fraction_critical", "values": [0.5, 0.8]}},
            }
        )
    )
    s = run_series(p, tmp_path / "out", workers=0)
    assert s["runs"] == 2
    doc = json.loads((tmp_path / "out" / "series.json").read_text())
    assert [r["value"] for r in doc["runs"]] == [0.5, 0.8]
    assert all(np.isfinite(r["mean_power_w"]) for r in doc["runs"])
    assert (tmp_path / "out" / "series.png").stat().st_size > 5000
    assert "| 0.8 |" in (tmp_path / "out" / "series.md").read_text()
    # a bad value fails before any run, naming the key
    p.write_text(
        yaml.safe_dump(
            {
                "base": str(tiny_config),
                "series": {"speed": {"key": "mill.speed_fraction_critical", "values": [0.5, 9.0]}},
            }
        )
    )
    with pytest.raises(ConfigError, match="mill.speed_fraction_critical = 9.0 is out of range"):
        run_series(p, tmp_path / "out2", workers=0)
    assert not (tmp_path / "out2" / "series.json").exists()


def test_timings_file_gets_one_line_per_command(tmp_path):
    t = tmp_path / "t.jsonl"
    r = CliRunner().invoke(
        main,
        ["--timings", str(t), "series", str(tmp_path / "none.yaml"), "-o", str(tmp_path / "o")],
    )
    assert r.exit_code == 2 and "cannot read the series file" in r.output
    assert not t.exists()  # a failed command records nothing
    r = CliRunner().invoke(
        main, ["--timings", str(t), "example-data", str(tmp_path), "--only", "hammer"]
    )
    assert r.exit_code == 0, r.output
    (line,) = t.read_text().splitlines()
    d = json.loads(line)
    assert d["command"] == "example-data" and d["wall_s"] > 0


def test_timings_file_in_a_missing_folder_is_made_and_a_bad_one_only_warns(tmp_path, caplog):
    """A fresh clone has no out/: the first stage's timing must not fail the stage (make
    would then delete its good output)."""
    t = tmp_path / "out" / "t.jsonl"
    r = CliRunner().invoke(
        main, ["--timings", str(t), "example-data", str(tmp_path / "d"), "--only", "hammer"]
    )
    assert r.exit_code == 0, r.output
    assert json.loads(t.read_text())["command"] == "example-data"
    blocker = tmp_path / "file"
    blocker.write_text("")
    r = CliRunner().invoke(
        main,
        [
            "--timings",
            str(blocker / "t.jsonl"),
            "example-data",
            str(tmp_path / "e"),
            "--only",
            "hammer",
        ],
    )
    assert r.exit_code == 0, r.output
    assert "could not append the wall time" in caplog.text
    assert (tmp_path / "e" / "hammer.h5").exists()


def test_the_whole_pipeline_end_to_end_through_the_command_line(tmp_path, tiny_config):
    """simulate -> fit-tf -> synth -> compare -> report on a tiny mill, as make demo runs it."""
    run = CliRunner()
    t = str(tmp_path / "timings.jsonl")
    # 15 s recorded (6 revolutions): enough for the period and the lifter peak
    data = yaml.safe_load(tiny_config.read_text())
    data["simulation"]["duration_s"] = E2E_DURATION_S
    tiny_config = tmp_path / "tiny.yaml"
    tiny_config.write_text(yaml.safe_dump(data))
    vx = VirtualExperiment(dimensions=2, duration_s=E2E_DURATION_S, settle_s=1.0, dt_s=1e-4)
    make_measured_recording(tmp_path / "measured.h5", config=tiny_config, vx=vx)
    steps = [
        ["simulate", str(tiny_config), "-o", str(tmp_path / "sim.h5")],
        ["example-data", str(tmp_path), "--only", "hammer"],
        [
            "fit-tf",
            str(tmp_path / "hammer.h5"),
            "-o",
            str(tmp_path / "bank.h5"),
            "--plot",
            str(tmp_path / "bank.png"),
        ],
        [
            "synth",
            str(tmp_path / "sim.h5"),
            str(tmp_path / "bank.h5"),
            "-o",
            str(tmp_path / "signal.h5"),
            "--pulse",
            "hertz",
            "--quasi-static",
            "remove",
            "--wav",
            str(tmp_path / "signal.wav"),
        ],
        [
            "compare",
            str(tmp_path / "signal.h5"),
            str(tmp_path / "measured.h5"),
            "-o",
            str(tmp_path / "compare"),
        ],
        [
            "report",
            str(tmp_path),
            "--sim",
            str(tmp_path / "sim.h5"),
            "--bank",
            str(tmp_path / "bank.h5"),
            "--signal",
            str(tmp_path / "signal.h5"),
            "--measured",
            str(tmp_path / "measured.h5"),
            "--compare-dir",
            str(tmp_path / "compare"),
            "--timings",
            t,
        ],
    ]
    for argv in steps:
        r = run.invoke(main, ["--timings", t, *argv])
        assert r.exit_code == 0, (argv[0], r.output)
    r = run.invoke(main, steps[-1])  # a second report needs --force
    assert r.exit_code == 2 and "report.md: output exists; pass --force" in r.output
    assert run.invoke(main, [*steps[-1], "--force"]).exit_code == 0
    report = (tmp_path / "report.md").read_text()
    assert 'The "measured" recording is synthetic' in report
    assert "## Periodicity" in report and "## Power draw" in report
    assert "| simulate |" in report and "| fit-tf |" in report
    for png in ("charge.png", "bank.png", "compare/power_time.png", "compare/order_spectrum.png"):
        assert (tmp_path / png).stat().st_size > 5000, png
        assert f"]({png})" in report or png == "bank.png"
    doc = json.loads((tmp_path / "compare" / "compare.json").read_text())
    assert {"a", "b", "period_discrepancy", "spectral_correlation"} <= set(doc)
    # the numbers: 6 revolutions give the period to about 0.15 % (one standard
    # uncertainty); the tolerances are 1 % of the rotation period and 0.1 of the lifter
    # order (a wrong period, a harmonic or the nominal would fail them)
    a, b = doc["a"], doc["b"]
    assert a["periodic"] and b["periodic"]
    assert_allclose(a["period_s"], 60.0 / 24.0, rtol=0.01)
    assert_allclose(b["period_s"], 60.0 / vx.true_speed_rpm, rtol=0.01)
    assert a["lifter_detected"] and b["lifter_detected"]
    assert_allclose([a["lifter_order"], b["lifter_order"]], 12.0, atol=0.1)
    # the period discrepancy is the virtual mill's speed difference, within 1 %
    expected = vx.true_speed_rpm / 24.0 - 1.0
    assert abs(doc["period_discrepancy"] - expected) < 0.01
    assert "## Periodicity" in report and "(true speed)" in report
    # the same pipeline against a WAV (the synthesised signal, uncalibrated): the report
    # takes it, with levels in dBFS and no invented numbers
    r = run.invoke(
        main,
        [
            "compare",
            str(tmp_path / "signal.h5"),
            str(tmp_path / "signal.wav"),
            "-o",
            str(tmp_path / "cmpwav"),
            "--b-speed-rpm",
            "24",
            "--b-lifters",
            "12",
            "--no-figures",
        ],
    )
    assert r.exit_code == 0, r.output
    r = run.invoke(
        main,
        [
            "report",
            str(tmp_path / "wavreport"),
            "--sim",
            str(tmp_path / "sim.h5"),
            "--bank",
            str(tmp_path / "bank.h5"),
            "--signal",
            str(tmp_path / "signal.h5"),
            "--measured",
            str(tmp_path / "signal.wav"),
            "--compare-dir",
            str(tmp_path / "cmpwav"),
        ],
    )
    assert r.exit_code == 0, r.output
    wrep = (tmp_path / "wavreport" / "report.md").read_text()
    for rep in (report, wrep):  # not the paper's config: no paper text, nothing invented
        for bad in ("Hosseini", "2.44 s", "? m", "NoneD", "nan", "None"):
            assert bad not in rep, bad
    assert "recording (`signal.wav`)" in wrep and "(stated speed)" in wrep
    assert "dBFS" in wrep and "dB re 20 uPa" in wrep
    assert "not scaled" in wrep  # a 40-ball scene is not a slice of a filled mill
    # provenance chain: the signal names the sim and the bank by hash
    with h5py.File(tmp_path / "signal.h5") as f:
        inputs = json.loads(f.attrs["inputs"])
    assert inputs["sim.h5"] == schema.sha256_file(tmp_path / "sim.h5")
    assert inputs["bank.h5"] == schema.sha256_file(tmp_path / "bank.h5")
