"""The package as pip users get it: the wheel builds without warnings, holds the configs
and the LICENSE, installs in a fresh venv and runs."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _source_copy(dest: Path) -> Path:
    """What the wheel is built from, copied: the checkout's build/ folder (left by an
    earlier in-tree build) must not put modules that have since moved into the wheel."""
    import shutil

    src = dest / "src"
    src.mkdir()
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy2(ROOT / name, src / name)
    shutil.copytree(
        ROOT / "millacoustic", src / "millacoustic", ignore=shutil.ignore_patterns("__pycache__")
    )
    return src


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    d = tmp_path_factory.mktemp("wheel")
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(_source_copy(d)),
            "--no-deps",
            "--no-build-isolation",
            "-w",
            str(d),
            "-v",
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    (whl,) = d.glob("millacoustic-*.whl")
    return whl, r.stdout + r.stderr


def test_wheel_builds_without_packaging_warnings(wheel):
    _, log = wheel
    bad = [
        line
        for line in log.splitlines()
        if "BuildBackendWarning" in line
        or "DeprecationWarning" in line
        or ("warning" in line.lower() and "license" in line.lower())
    ]
    assert not bad, bad


def test_wheel_holds_the_package_as_it_is_and_nothing_else(wheel):
    whl, _ = wheel
    modules = {n for n in zipfile.ZipFile(whl).namelist() if n.endswith(".py")}
    source = {p.relative_to(ROOT).as_posix() for p in (ROOT / "millacoustic").rglob("*.py")}
    assert modules == source, (sorted(modules - source), sorted(source - modules))


def test_wheel_holds_the_configs_and_the_license(wheel):
    whl, _ = wheel
    names = zipfile.ZipFile(whl).namelist()
    for cfg in (ROOT / "configs").glob("*.yaml"):
        assert f"millacoustic/configs/{cfg.name}" in names
    assert any(n.endswith("licenses/LICENSE") for n in names)
    meta = zipfile.ZipFile(whl).read(next(n for n in names if n.endswith("METADATA"))).decode()
    assert "License-Expression: MIT" in meta


def _fresh_venv(tmp_path, whl) -> Path:
    """A venv with the wheel installed (no downloads: --no-deps), whose dependencies come
    from this interpreter's site-packages through a .pth line."""
    import site
    import sysconfig

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    py = venv / "bin" / "python"
    purelib = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    deps = sysconfig.get_paths()["purelib"]
    Path(purelib, "deps.pth").write_text(deps + "\n" + "\n".join(site.getsitepackages()) + "\n")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "--python",
            str(py),
            "install",
            "--no-deps",
            "--no-index",
            "-q",
            str(whl),
        ],  # fmt: skip
        check=True,
        timeout=300,
    )
    return venv


def _run(venv, *args, cwd):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    return subprocess.run(
        [str(venv / "bin" / "millac"), *map(str, args)],
        cwd=cwd, capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip


def test_installed_wheel_runs_help_and_init_config(wheel, tmp_path):
    venv = _fresh_venv(tmp_path, wheel[0])
    work = tmp_path / "work"
    work.mkdir()
    r = subprocess.run(
        [str(venv / "bin" / "python"), "-c", "import millacoustic; print(millacoustic.__file__)"],
        cwd=work, capture_output=True, text=True,
    )  # fmt: skip
    assert str(venv) in r.stdout, r.stdout + r.stderr  # the wheel, not this checkout
    r = _run(venv, "--help", cwd=work)
    assert r.returncode == 0 and "init-config" in r.stdout and "import" in r.stdout
    r = _run(venv, "init-config", "mill.yaml", cwd=work)
    assert r.returncode == 0, r.stderr
    assert "diameter_m: 1.524" in (work / "mill.yaml").read_text()


@pytest.mark.slow
def test_installed_wheel_runs_a_tiny_simulate(wheel, tmp_path):
    venv = _fresh_venv(tmp_path, wheel[0])
    work = tmp_path / "work"
    work.mkdir()
    assert _run(venv, "init-config", "mill.yaml", cwd=work).returncode == 0
    r = _run(
        venv, "-q", "simulate", "mill.yaml", "-o", "sim.h5", "--set", "charge.count=10",
        "--set", "simulation.duration_s=0.2", "--set", "simulation.settle_s=0.1", cwd=work,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr[-2000:]
    assert (work / "sim.h5").stat().st_size > 0


def _py(venv, code: str, *, cwd):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    return subprocess.run(
        [str(venv / "bin" / "python"), "-c", code],
        cwd=cwd, capture_output=True, text=True, timeout=600, env=env,
    )  # fmt: skip


@pytest.mark.slow
def test_installed_wheel_makes_the_example_data_and_runs_the_pipeline(wheel, tmp_path):
    """From the wheel alone: example-data (the lab's config is package data, not a path into
    a checkout), then simulate, fit-tf, synth and compare on a short 2D run."""
    venv = _fresh_venv(tmp_path, wheel[0])
    work = tmp_path / "work"
    work.mkdir()
    r = _run(venv, "-q", "example-data", "ex", "--only", "hammer", cwd=work)
    assert r.returncode == 0, r.stderr[-2000:]
    # the measured half of `example-data ex`, shortened: the paper's config found in the
    # installed package, 40 balls in 2D for 6 s
    r = _py(
        venv,
        "from millacoustic.lab.experiment import PAPER_CONFIG, VirtualExperiment, "
        "make_measured_recording\n"
        "import millacoustic, pathlib\n"
        "assert pathlib.Path(millacoustic.__file__).parent in PAPER_CONFIG.parents, PAPER_CONFIG\n"
        "vx = VirtualExperiment(dimensions=2, duration_s=6.0, settle_s=1.0, dt_s=1e-4)\n"
        "make_measured_recording('ex/measured.h5', vx=vx, overrides=['charge.count=40'])\n",
        cwd=work,
    )
    assert r.returncode == 0, r.stderr[-2000:]
    assert _run(venv, "init-config", "mill.yaml", cwd=work).returncode == 0
    steps = [
        ["simulate", "mill.yaml", "-o", "sim.h5", "--set", "charge.count=40",
         "--set", "simulation.dimensions=2", "--set", "simulation.duration_s=6",
         "--set", "simulation.settle_s=1"],
        ["fit-tf", "ex/hammer.h5", "-o", "bank.h5"],
        ["synth", "sim.h5", "bank.h5", "-o", "signal.h5", "--quasi-static", "remove"],
        ["compare", "signal.h5", "ex/measured.h5", "-o", "compare"],
    ]  # fmt: skip
    for argv in steps:
        r = _run(venv, "-q", *argv, cwd=work)
        assert r.returncode == 0, (argv, r.stderr[-2000:])
    assert (work / "compare" / "compare.json").exists()
