"""The package's nodes started as their own processes, the way ``ros2 run nip_twin EXE``
resolves them (``get_package_prefix('nip_twin')/lib/nip_twin/EXE``).

Shared by the main job (:mod:`nip_twin.nodes.demo`), the tests with real processes
(``tests/ros/ros_helpers.py``) and the ROS benchmarks (``bench/_common.py``).
"""

from __future__ import annotations

import os
import signal
import subprocess

__all__ = ["executable", "NodeProcess"]


def executable(name: str) -> str:
    """``<prefix>/lib/nip_twin/<name>`` of the installed package (needs the ament index)."""
    from ament_index_python.packages import get_package_prefix

    return os.path.join(get_package_prefix("nip_twin"), "lib", "nip_twin", name)


class NodeProcess:
    """``executable(exe) *args`` as a child process; stdout and stderr go to ``log_path``.

    ``stop()`` sends SIGINT (or ``sig``), waits ``timeout`` seconds, then kills; it returns
    the exit code (negative: the signal that ended it).
    """

    def __init__(self, exe: str, args: list[str], log_path: str, cwd: str | None = None, preexec_fn=None):
        self.name = exe
        self.log_path = str(log_path)
        self.cmd = [executable(exe), *args]
        self._log = open(self.log_path, "w")
        self.proc = subprocess.Popen(self.cmd, stdout=self._log, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, cwd=cwd, preexec_fn=preexec_fn)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def alive(self) -> bool:
        return self.proc.poll() is None

    def output(self) -> str:
        if not self._log.closed:
            self._log.flush()
        with open(self.log_path) as f:
            return f.read()

    def lines(self, prefix: str) -> list[str]:
        """Output lines that start with ``prefix``."""
        return [ln for ln in self.output().splitlines() if ln.startswith(prefix)]

    def stop(self, timeout: float = 5.0, sig: int = signal.SIGINT) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(timeout)
        self._log.close()
        return self.proc.returncode
