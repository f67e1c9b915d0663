"""The colcon workspace is usable: interfaces import, executables resolve like `ros2 run`."""
import math
import os

import pytest

rclpy = pytest.importorskip("rclpy")
ament_index_python = pytest.importorskip("ament_index_python")

from ament_index_python.packages import get_package_prefix, get_package_share_directory  # noqa: E402

REPO_ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

# the executables the package promises (README: `ros2 run nip_twin EXE`); a node missing from
# the sources fails here, it does not drop out of the list
EXPECTED = ["monitor", "nip-twin", "recorder", "replay", "simulator"]
NODE_MODULES = ["nip_twin.nodes._descriptors", "nip_twin.nodes._parameters", "nip_twin.nodes._process",
                "nip_twin.nodes._startup", "nip_twin.nodes.demo", "nip_twin.nodes.monitor",
                "nip_twin.nodes.recorder", "nip_twin.nodes.replay", "nip_twin.nodes.simulator"]


def test_interfaces_import_with_fields_and_constants():
    from nip_twin_msgs.msg import NipState, NipStateBatch, OperatingPoint, VibrationStatus
    from nip_twin_msgs.srv import Kick

    fields = NipState.get_fields_and_field_types()
    for name in ("x1", "x2", "v1", "v2", "penetration", "contact_half_width", "contact_force"):
        assert fields[name] == "double"
    assert fields["contact_lost"] == "boolean"
    assert fields["header"] == "std_msgs/Header"
    assert NipStateBatch.get_fields_and_field_types()["x1"] == "sequence<double>"
    assert NipStateBatch.get_fields_and_field_types()["contact_lost"] == "sequence<boolean>"
    assert OperatingPoint.get_fields_and_field_types()["held"] == "string"
    assert VibrationStatus.REGIME_UNKNOWN == 0
    assert VibrationStatus.REGIME_CONTACT_LOST == 5
    assert set(Kick.Request.get_fields_and_field_types()) == {"dx1", "dx2", "dv1", "dv2", "mode"}
    assert set(Kick.Response.get_fields_and_field_types()) == {"success", "message"}


def test_packages_resolve_through_the_ament_index():
    prefix = get_package_prefix("nip_twin")
    assert os.path.isdir(prefix)
    assert os.path.isfile(os.path.join(get_package_share_directory("nip_twin"), "package.xml"))
    assert os.path.isdir(get_package_prefix("nip_twin_msgs"))
    for yaml_file in sorted(os.listdir(os.path.join(REPO_ROOT, "config"))) if os.path.isdir(
            os.path.join(REPO_ROOT, "config")) else []:
        if yaml_file.endswith(".yaml"):
            installed = os.path.join(get_package_share_directory("nip_twin"), "config", yaml_file)
            assert os.path.isfile(installed), f"{yaml_file} not installed to {installed}"


def test_the_readme_documents_the_promised_executables():
    with open(os.path.join(REPO_ROOT, "README.md")) as f:
        readme = f.read()
    nodes = readme[readme.index("## Nodes"):]
    table = nodes[:nodes.index("###")]        # the README's table of executables
    for exe in EXPECTED:
        assert f"`{exe}`" in (readme if exe == "nip-twin" else table), exe


@pytest.mark.parametrize("exe", EXPECTED)
def test_executable_resolves_like_ros2_run(exe):
    # `ros2 run nip_twin EXE` runs get_package_prefix('nip_twin')/lib/nip_twin/EXE
    path = os.path.join(get_package_prefix("nip_twin"), "lib", "nip_twin", exe)
    assert os.path.isfile(path), f"{path} missing: was the package rebuilt after adding {exe}?"
    assert os.access(path, os.X_OK)
    with open(path, "rb") as f:
        assert b"python" in f.readline()


def test_nip_state_serialization_round_trip():
    from rclpy.serialization import deserialize_message, serialize_message

    from nip_twin_msgs.msg import NipState, NipStateBatch

    msg = NipState()
    msg.header.stamp.sec = 12
    msg.header.stamp.nanosec = 345_000_000
    msg.header.frame_id = "nip1"
    msg.x1, msg.x2, msg.v1, msg.v2 = 1.5e-6, -2.25e-6, 3.0e-4, -1.0e-4
    msg.penetration = 5.0e-4
    msg.contact_half_width = 7.5e-3
    msg.contact_force = 2.0e4
    msg.contact_lost = True
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 8 * 7
    back = deserialize_message(data, NipState)
    assert back == msg
    assert back.header.frame_id == "nip1" and back.contact_lost is True

    batch = NipStateBatch(sample_period=1e-3, x1=[0.0, 1e-6, math.pi], contact_lost=[False, True, False])
    back = deserialize_message(serialize_message(batch), NipStateBatch)
    assert list(back.x1) == [0.0, 1e-6, math.pi]
    assert list(back.contact_lost) == [False, True, False]


def test_installed_cli_runs_like_a_user_runs_it():
    # `nip-twin` as installed by colcon (what `./dev shell` puts on PATH and `ros2 run
    # nip_twin nip-twin` starts): prints the parameters and derived quantities as JSON, and
    # finds the packaged config/nip.yaml from the install prefix.
    import json
    import subprocess

    exe = os.path.join(get_package_prefix("nip_twin"), "lib", "nip_twin", "nip-twin")
    out = subprocess.run([exe, "params", "--json"], capture_output=True, text=True, check=True, cwd="/")
    derived = json.loads(out.stdout)["derived"]
    assert derived["static_force_N"] == pytest.approx(60_000.0)
    bad = subprocess.run([exe, "params", "--thickness-mm", "-1"], capture_output=True, text=True, cwd="/")
    assert bad.returncode == 2 and "--thickness-mm" in bad.stderr and "-1" in bad.stderr and "[0.05, 50]" in bad.stderr, bad.stderr


@pytest.mark.parametrize("module", NODE_MODULES)
def test_each_node_module_imports_first_in_a_fresh_interpreter(module):
    """No import circle: each module of nip_twin/nodes imports on its own, before any other."""
    import subprocess
    import sys

    out = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]


# The import-cycle scan of the whole package (nodes included) is tests/test_import_cycles.py.
