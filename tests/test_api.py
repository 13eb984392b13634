"""The notebook API: the example of docs/api.md runs, and matplotlib is left alone."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def doc_code() -> str:
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks, "docs/api.md has no python block"
    return "\n".join(blocks)


def test_docs_api_example_runs_and_leaves_matplotlib_alone(tmp_path):
    # in a fresh interpreter: the backend chosen before millac must stay, pyplot unloaded
    code = (
        "import matplotlib\n"
        "matplotlib.use('pdf')\n" + doc_code() + "\nimport sys\n"
        "from matplotlib.figure import Figure\n"
        "assert isinstance(fig, Figure)\n"
        "assert matplotlib.get_backend() == 'pdf', matplotlib.get_backend()\n"
        "assert 'matplotlib.pyplot' not in sys.modules\n"
        "assert sim.shell_load_n.shape[1] == sim.bin_deg.size\n"
        "assert abs(sig.time_s[-1] - sim.time_s[-1]) < 1e-3\n"
        "assert cmp.json['a']['name'] == cmp.json['b']['name']\n"
        "print('API-OK')\n"
    )
    r = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr[-3000:]
    assert "API-OK" in r.stdout
    assert (tmp_path / "orders.svg").read_text().lstrip().startswith("<?xml")


def test_stage_names_are_plain_functions_with_signatures():
    import inspect

    import millacoustic as mc
    from millacoustic import api

    for name in ("simulate", "fit_tf", "synth", "compare", "plot_bank", "plot_comparison"):
        f = getattr(mc, name)
        assert inspect.isfunction(f), (name, type(f))
        assert f is getattr(api, name)
        assert "output" in inspect.signature(f).parameters or name.startswith("plot")
    assert set(mc.__all__) == set(api.__all__) | {"__version__"}
    with pytest.raises(AttributeError):
        mc.no_such_thing  # noqa: B018


def test_importing_millacoustic_changes_no_import_state():
    # in a fresh interpreter: sys.meta_path and sys.path_hooks are what they were before
    code = (
        "import sys\n"
        "before = (list(sys.meta_path), list(sys.path_hooks))\n"
        "import millacoustic, millacoustic.cli\n"
        "import millacoustic.dem.stage, millacoustic.tf.stage, millacoustic.synthesis.stage\n"
        "import millacoustic.analysis.stage\n"
        "assert (list(sys.meta_path), list(sys.path_hooks)) == before, sys.meta_path\n"
        "import inspect, types\n"
        "assert isinstance(millacoustic.synth, types.FunctionType)\n"
        "print(inspect.signature(millacoustic.synth))\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "(sim, bank" in r.stdout
