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


def test_stage_names_are_functions_and_modules():
    import millacoustic as mc
    from millacoustic.fit_tf import fit_bank

    assert callable(mc.fit_tf) and callable(mc.simulate)
    assert mc.fit_tf.fit_bank is fit_bank  # the module stays reachable
    from millacoustic import synth

    assert callable(synth) and hasattr(synth, "synth")
    with pytest.raises(AttributeError):
        mc.no_such_thing  # noqa: B018
