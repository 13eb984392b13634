"""numba's on-disk cache and kernels that call into other files (millacoustic._numba)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

from millacoustic.dem import step, step_par

CALLER = """
import os, sys
import numba
import callee
from millacoustic._numba import cache_on_sources

@numba.njit(cache=True)
def f():
    return callee.g()

if os.environ.get("KEYED") == "1":
    cache_on_sources([sys.modules[__name__], callee], [__file__, callee.__file__])
print(f())
"""


def _run(tmp_path, keyed):
    env = {**os.environ, "KEYED": keyed, "NUMBA_CACHE_DIR": str(tmp_path / f"cache{keyed}")}
    env["PYTHONPATH"] = os.pathsep.join([str(tmp_path), env.get("PYTHONPATH", "")])
    out = subprocess.run(
        [sys.executable, str(tmp_path / "caller.py")], env=env, capture_output=True, text=True
    )
    assert out.returncode == 0, out.stderr
    return int(out.stdout.split()[-1])


def _callee(tmp_path, value, mtime):
    p = tmp_path / "callee.py"
    p.write_text(f"import numba\n\n@numba.njit(cache=True)\ndef g():\n    return {value}\n")
    os.utime(p, (mtime, mtime))


def test_an_edit_of_a_called_kernel_recompiles_the_caller(tmp_path):
    # numba keys a cached kernel on its own file: the caller would keep the callee's old
    # code (here 1 after the edit to 2) unless keyed on both files
    (tmp_path / "caller.py").write_text(textwrap.dedent(CALLER))
    _callee(tmp_path, 1, 1_700_000_000)
    assert _run(tmp_path, "1") == 1
    _callee(tmp_path, 2, 1_700_000_100)  # the same size: only the time tells
    assert _run(tmp_path, "1") == 2


def test_the_time_step_kernels_are_keyed_on_every_kernel_source():
    files = {os.path.basename(f) for f in step.KERNEL_FILES}
    assert {"step_walls.py", "step_pairs.py", "geometry.py", "step_par.py"} <= files
    assert all(os.path.exists(f) for f in step.KERNEL_FILES)
    stamps = {
        k._cache._cache_file._source_stamp
        for k in (step.advance, step.wall_pass, step.pair_pass, step_par.advance_par)
    }
    want = tuple((os.stat(f).st_mtime, os.stat(f).st_size) for f in step.KERNEL_FILES)
    assert stamps == {want}
