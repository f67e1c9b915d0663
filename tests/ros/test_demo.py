"""The README's main command (`./dev demo` -> python -m nip_twin.nodes.demo) end to end:
simulator + monitor + recorder as real processes, the bag read back."""
import os
import re
import subprocess
import sys

import pytest

pytest.importorskip("rclpy")

from ros_helpers import REPO_ROOT  # noqa: E402


def _private_tmp(tmp_path):
    """A TMPDIR of the test's own, so that what the demo leaves there can be seen."""
    tmp = tmp_path / "tmp"
    tmp.mkdir()
    return tmp, dict(os.environ, TMPDIR=str(tmp))


def test_demo_runs_simulator_monitor_and_recorder(tmp_path):
    bag = tmp_path / "demo_bag"
    tmp, env = _private_tmp(tmp_path)
    # a simulator-only and a monitor-only override: each reaches only the node that declares it
    # (the other would refuse an unknown name and exit 2)
    proc = subprocess.run([sys.executable, "-m", "nip_twin.nodes.demo", "--duration", "3", "--bag", str(bag),
                           "-p", "block_duration_s:=0.02", "-p", "stale_timeout_s:=5.0"],
                          cwd=REPO_ROOT, capture_output=True, text=True, timeout=180, env=env)
    out = proc.stdout
    assert proc.returncode == 0, out + proc.stderr
    # the nodes' logs are removed after a run in which every step worked
    assert not list(tmp.glob("nip_twin_demo_*")), list(tmp.iterdir())
    assert "logs are kept" not in proc.stderr
    assert re.search(r"simulator: published \d+ samples .* Hz achieved", out), out
    assert re.search(r"monitor: nip .*measured .*amplitude", out, re.S), out
    counts = dict(re.findall(r"/demo\d+/(\w+) (\d+)", out.split("read back with rosbags")[1]))
    assert int(counts["state"]) > 2000 and int(counts["contact_force"]) > 2000, out
    assert int(counts["operating_point"]) == 1
    assert (bag / "metadata.yaml").is_file() and list(bag.glob("*.mcap"))


@pytest.mark.parametrize("arg,words", [("speed_mpm:=5000.0", ("speed_mpm", "5000", "3000")),
                                       ("speed_mmp:=500.0", ("unknown parameter(s) 'speed_mmp'",))])
def test_demo_rejects_a_bad_parameter_with_its_range(tmp_path, arg, words):
    proc = subprocess.run([sys.executable, "-m", "nip_twin.nodes.demo", "--duration", "1", "--bag",
                           str(tmp_path / "b"), "-p", arg], cwd=REPO_ROOT,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert all(w in proc.stderr for w in words), proc.stderr
    assert "Traceback" not in proc.stderr
    assert not (tmp_path / "b").exists()


def test_demo_keeps_the_logs_of_a_failed_node_and_says_where(tmp_path):
    # The simulator refuses a negative block duration at start (exit 2): the demo fails and
    # keeps the nodes' logs, naming the directory.
    tmp, env = _private_tmp(tmp_path)
    proc = subprocess.run([sys.executable, "-m", "nip_twin.nodes.demo", "--duration", "1", "--bag",
                           str(tmp_path / "b"), "-p", "block_duration_s:=-1.0"], cwd=REPO_ROOT,
                          capture_output=True, text=True, timeout=180, env=env)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    kept = list(tmp.glob("nip_twin_demo_*"))
    assert len(kept) == 1 and f"logs are kept in {kept[0]}" in proc.stderr, (kept, proc.stderr)
    assert sorted(f.name for f in kept[0].iterdir()) == ["monitor.log", "recorder.log", "simulator.log"]
    assert "block_duration_s" in (kept[0] / "simulator.log").read_text()
