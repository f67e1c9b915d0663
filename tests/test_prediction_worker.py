"""The prediction worker process does not outlive a monitor that was killed
(nip_twin/prediction_worker.py: orphaned spawn children were left after test runs that
SIGKILLed a monitor)."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

_SCRIPT = """
import sys, time
from nip_twin.prediction_worker import PredictionWorker
w = PredictionWorker(mode="process")
print(*w._pool._processes, flush=True)
time.sleep(120)
"""


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, ProcessLookupError):
        return False
    return state not in ("Z", "X")


def test_the_worker_exits_when_its_parent_is_killed():
    from nip_twin.prediction_worker import PARENT_CHECK_S

    parent = subprocess.Popen([sys.executable, "-c", _SCRIPT], stdout=subprocess.PIPE, text=True,
                              cwd=Path(__file__).resolve().parents[1])
    try:
        pids = [int(x) for x in parent.stdout.readline().split()]
        assert len(pids) == 1, pids
        assert _alive(pids[0])
    finally:
        parent.send_signal(signal.SIGKILL)
        parent.wait(timeout=30)
    deadline = time.monotonic() + 20 * PARENT_CHECK_S + 30     # generous under load
    while _alive(pids[0]) and time.monotonic() < deadline:
        time.sleep(0.2)
    alive = _alive(pids[0])
    if alive:
        os.kill(pids[0], signal.SIGKILL)
    assert not alive, f"the worker {pids[0]} outlived its killed parent"
