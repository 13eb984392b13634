"""Property-based fuzzing of the config reader and the stage-file readers, through the CLI.

Postcondition for any input: exit 0, or a one-line message with exit 1 or 2 -- never an
internal error (70) or a crash -- and a good output is never replaced by a partial or
failed one, and no temporary file is left behind.
"""

from __future__ import annotations

import copy
import shutil
import tempfile
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from io_helpers import tiny_bank, tiny_hammer, tiny_signal, tiny_sim

from millacoustic.cli import main

ROOT = Path(__file__).resolve().parents[1]
BASE = yaml.safe_load((ROOT / "configs" / "hosseini2011.yaml").read_text())
FUZZ = settings(
    deadline=None,
    max_examples=40,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
    derandomize=True,
)
GOOD = b"a good output that must survive"

scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=8),
    st.sampled_from(["auto", "north", "1e-4", "nan", "inf", "-0"]),
)
values = st.recursive(
    scalars,
    lambda c: st.one_of(
        st.lists(c, max_size=3), st.dictionaries(st.text(max_size=5), c, max_size=3)
    ),
    max_leaves=6,
)
keys = st.sampled_from(
    [(s, k) for s, sec in BASE.items() if isinstance(sec, dict) for k in sec]
    + [("mill", "speed_fraction_critical"), ("charge", "count"), ("charge", "positions_m")]
    + [("mill", "lifters"), ("nope", "x"), ("charge", "nope")]
)


def _check(result, out: Path | None = None) -> None:
    assert result.exit_code in (0, 1, 2), result.output
    assert "internal error" not in result.output and "Traceback" not in result.output
    if result.exit_code != 0:
        assert result.output.strip().count("\n") == 0, result.output
        if out is not None:
            assert out.read_bytes() == GOOD
    if out is not None:
        assert not [p for p in out.parent.iterdir() if p.name.startswith(".")]


def _simulate_check(cfg_text: bytes | str, overrides=()) -> None:
    with tempfile.TemporaryDirectory() as d:
        cfg = Path(d) / "c.yaml"
        if isinstance(cfg_text, str):
            cfg.write_text(cfg_text)
        else:
            cfg.write_bytes(cfg_text)
        out = Path(d) / "sim.h5"
        out.write_bytes(GOOD)
        args = ["simulate", str(cfg), "-o", str(out)]  # no --force: a valid config stops here
        for o in overrides:
            args += ["--set", o]
        _check(CliRunner().invoke(main, args), out)


def test_base_files_are_valid(base_files, tmp_path):
    """The fuzz starts from files every stage accepts (else it tests nothing)."""
    f = base_files
    for args in (
        ["synth", f["sim"], f["bank"], "-o", tmp_path / "s.h5"],
        ["fit-tf", f["hammer"], "-o", tmp_path / "b.h5"],
        ["compare", f["signal"], f["signal"], "-o", tmp_path / "c", "--no-figures"],
    ):
        r = CliRunner().invoke(main, [str(a) for a in args])
        assert r.exit_code == 0, r.output


@FUZZ
@given(st.lists(st.tuples(keys, values), min_size=1, max_size=3))
def test_config_with_random_values(changes):
    data = copy.deepcopy(BASE)
    for (sec, key), v in changes:
        if not isinstance(data.get(sec), dict):
            data[sec] = {}
        data[sec][key] = v
    _simulate_check(yaml.safe_dump(data, allow_unicode=True))


@FUZZ
@given(
    st.one_of(
        st.binary(max_size=300),
        st.text(max_size=300),
        st.sampled_from(
            [
                "mill: {diameter_m: 1}\nmill: {length_m: 1}\n",
                "mill:\n  diameter_m: 1\n  diameter_m: 2\n",
                ": :\n- [",
                "- 1\n- 2\n",
                "&a [*a]",
                "mill: !!python/object:os.system {}\n",
            ]
        ),
    )
)
def test_config_random_text(text):
    _simulate_check(text)


@FUZZ
@given(st.lists(st.tuples(keys, values), min_size=1, max_size=3))
def test_set_overrides(items):
    _simulate_check(
        (ROOT / "configs" / "hosseini2011.yaml").read_text(),
        [f"{s}.{k}={yaml.safe_dump(v, default_flow_style=True).strip().removesuffix('...').strip()}"
         for (s, k), v in items],
    )  # fmt: skip


# ----------------------------------------------------------------------- stage files
@pytest.fixture(scope="module")
def base_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz_base")
    return {
        "sim": tiny_sim(d / "sim.h5", n=256),
        "bank": tiny_bank(d / "bank.h5"),
        "hammer": tiny_hammer(d / "hammer.h5"),
        "signal": tiny_signal(d / "signal.h5", seconds=6.0, fs=500.0),
    }


arrays = st.one_of(
    st.sampled_from(
        [
            np.zeros(0),
            np.zeros((0, 0)),
            np.float64(3.0),
            np.array([b"north", b"south"]),
            np.full((2, 3), np.nan),
            np.full(4, np.inf),
            np.zeros((2, 2, 2)),
            np.array([-1.0, 720.0]),
            np.ones((3, 1), np.int8),
            np.array([True, False]),
        ]
    ),
    st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6).map(np.array),
)
attr_values = st.one_of(
    st.sampled_from(["north", "", b"\xff", np.nan, np.inf, -1.0, 0.0, 1e300, [1, 2], "simulate"]),
    st.integers(min_value=-5, max_value=5),
)


@st.composite
def mutations(draw):
    kind = draw(st.sampled_from(["dataset", "delete", "attr", "dsattr", "bytes", "junk"]))
    return kind, draw(st.integers(0, 10**6)), draw(arrays), draw(attr_values)


def _mutate(path: Path, mutation) -> None:
    kind, k, arr, attr = mutation
    if kind == "junk":
        path.write_bytes(np.random.default_rng(k).bytes(k % 2000))
        return
    if kind == "bytes":
        raw = bytearray(path.read_bytes())
        rng = np.random.default_rng(k)
        for i in rng.integers(0, len(raw), 1 + k % 8):
            raw[i] ^= 1 + int(rng.integers(0, 255))
        path.write_bytes(bytes(raw))
        return
    with h5py.File(path, "a") as f:
        names = []
        f.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        name = names[k % len(names)]
        if kind in ("dataset", "delete"):
            for a in list(f[name].attrs):  # dimension scales: detach by deleting the owner
                if a in ("DIMENSION_LIST", "REFERENCE_LIST"):
                    del f[name].attrs[a]
            del f[name]
            if kind == "dataset":
                f[name] = arr
        else:
            target = f if kind == "attr" else f[name]
            keys_ = sorted(target.attrs) or ["x"]
            key = keys_[k % len(keys_)]
            if k % 3 == 0:
                target.attrs.pop(key, None)
            else:
                target.attrs[key] = attr


def _stage_check(base_files, which: str, mutation, command) -> None:
    with tempfile.TemporaryDirectory() as d:
        d = Path(d)
        files = {k: shutil.copy(v, d / v.name) for k, v in base_files.items()}
        files = {k: Path(v) for k, v in files.items()}
        try:
            _mutate(files[which], mutation)
        except (OSError, KeyError, TypeError, ValueError):
            return  # h5py refused the mutation itself
        out = d / "out" / "o.h5"
        out.parent.mkdir()
        out.write_bytes(GOOD)
        _check(CliRunner().invoke(main, [str(a) for a in command(files, out)]), out)


@settings(FUZZ, max_examples=30)
@given(st.sampled_from(["sim", "bank"]), mutations())
def test_synth_inputs(base_files, which, mutation):
    _stage_check(
        base_files,
        which,
        mutation,
        lambda f, out: ["synth", f["sim"], f["bank"], "-o", out, "--force"],
    )


@settings(FUZZ, max_examples=25)
@given(mutations())
def test_fit_tf_inputs(base_files, mutation):
    _stage_check(
        base_files, "hammer", mutation, lambda f, out: ["fit-tf", f["hammer"], "-o", out, "--force"]
    )


@settings(FUZZ, max_examples=10)
@given(mutations())
def test_compare_inputs(base_files, mutation):
    _stage_check(
        base_files,
        "signal",
        mutation,
        lambda f, out: [
            "compare",
            f["signal"],
            f["signal"],
            "-o",
            out.parent / "cmp",
            "--no-figures",
        ],
    )
