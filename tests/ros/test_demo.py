"""The README's main command (`./dev demo` -> python -m nip_twin.nodes.demo) end to end."""
import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from ros_helpers import REPO_ROOT  # noqa: E402


def test_demo_measures_what_the_twin_predicts():
    proc = subprocess.run([sys.executable, "-m", "nip_twin.nodes.demo", "--duration", "4"], cwd=REPO_ROOT,
                          capture_output=True, text=True, timeout=120, env=dict(os.environ))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = proc.stdout
    assert "(0 missing)" in out, out
    growth = re.search(r"growth rate \(Re lambda\)\s+(\S+) 1/s\s+(\S+) 1/s", out)
    freq = re.search(r"frequency\s+(\S+) Hz\s+(\S+) Hz", out)
    assert growth and freq, out
    measured, predicted = map(float, growth.groups())
    assert predicted < 0 and "stable" in out
    # 4 s of a decaying vibration: the log-envelope slope matches Re(lambda) to ~10 %
    assert measured == pytest.approx(predicted, rel=0.1), out
    assert float(freq.group(1)) == pytest.approx(float(freq.group(2)), rel=0.01), out


def test_demo_rejects_a_bad_parameter_with_its_range():
    proc = subprocess.run([sys.executable, "-m", "nip_twin.nodes.demo", "--duration", "1", "-p",
                           "speed_mpm:=5000.0"], cwd=REPO_ROOT, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "speed_mpm" in proc.stderr and "5000" in proc.stderr and "3000" in proc.stderr, proc.stderr
