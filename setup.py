"""ament_python build of the nip_twin package (ROS 2 Jazzy).

Executables go to <prefix>/lib/nip_twin/ (see setup.cfg), which is where `ros2 run nip_twin EXE`
looks. Only entry points whose module exists are registered, so a partial checkout still
builds without broken executables.
"""
import glob
import os

from setuptools import find_packages, setup

package_name = "nip_twin"
here = os.path.dirname(os.path.abspath(__file__))

_ENTRY_POINTS = [
    # (console script, module, function)
    ("simulator", "nip_twin.nodes.simulator", "main"),
    ("monitor", "nip_twin.nodes.monitor", "main"),
    ("recorder", "nip_twin.nodes.recorder", "main"),
    ("replay", "nip_twin.nodes.replay", "main"),
    ("foxglove_view", "nip_twin.nodes.foxglove_view", "main"),
    ("nip-twin", "nip_twin.cli", "main"),
]
# Installed as plain scripts instead (scripts/NAME, the same function): a console-script entry
# point's wrapper searches the installed distributions' metadata before every run, which the
# quick `nip-twin params` should not pay for (bench/bench_startup.py).
_SCRIPTS = {"nip-twin": "scripts/nip-twin"}


def _module_exists(module: str) -> bool:
    base = os.path.join(here, *module.split("."))
    return os.path.isfile(base + ".py") or os.path.isfile(os.path.join(base, "__init__.py"))


console_scripts = [
    f"{name} = {module}:{func}" for name, module, func in _ENTRY_POINTS
    if _module_exists(module) and name not in _SCRIPTS
]

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["tests", "tests.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", sorted(glob.glob("config/*.yaml"))),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="nip_twin developers",
    maintainer_email="nip-twin-dev@users.noreply.github.com",
    description="Digital twin and vibration monitor of a calender soft nip (ROS 2 nodes + core).",
    license="Apache-2.0",
    entry_points={"console_scripts": console_scripts},
    scripts=sorted(_SCRIPTS.values()),
)
