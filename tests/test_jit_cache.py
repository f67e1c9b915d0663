"""The numba cache follows every kernel module's source (nip_twin/_jit.py): a change in
``model.py`` reaches the integrator's cached kernels, which numba's own per-file check
misses (a stale compiled integrator would keep running the old model)."""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nip_twin._jit import HAVE_NUMBA

REPO = Path(__file__).resolve().parents[1]

# x1 after one step from 1 µm: with FLUSH_TO_ZERO raised to 1 mm the step comes out as 0.
SCRIPT = """
from nip_twin.integrator import NipIntegrator
from nip_twin.params import NipParameters
i = NipIntegrator(NipParameters.default(), initial=(1e-6, 0.0, 0.0, 0.0))
i.advance_steps(1)
print(repr(float(i.state[0])))
"""


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed or disabled")
def test_a_change_in_model_py_recompiles_the_integrator_kernels(tmp_path):
    shutil.copytree(REPO / "nip_twin", tmp_path / "nip_twin", ignore=shutil.ignore_patterns("__pycache__", "nodes"))
    shutil.copytree(REPO / "config", tmp_path / "config")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}

    def run() -> float:
        out = subprocess.run([sys.executable, "-c", SCRIPT], cwd=tmp_path, env=env, capture_output=True,
                             text=True, timeout=300)
        assert out.returncode == 0, out.stderr
        return float(out.stdout.strip().splitlines()[-1])

    before = run()
    assert run() == before != 0.0                       # second run: from the cache
    model = tmp_path / "nip_twin" / "model.py"
    text = model.read_text()
    assert "FLUSH_TO_ZERO = 1e-200" in text
    model.write_text(text.replace("FLUSH_TO_ZERO = 1e-200", "FLUSH_TO_ZERO = 1e-3"))
    assert run() == 0.0, "the integrator's cached kernel still runs the old model.rk4_step"
    caches = sorted(p.name for p in (tmp_path / "nip_twin" / "__pycache__").glob("numba-*"))
    assert len(caches) == 2, caches
