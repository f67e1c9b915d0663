"""Shared helpers of the bag tests (tests/bags/, tests/test_twin_replay.py, tests/test_security.py):
nip_twin_msgs types from the .msg files, serialized NipState samples, a small bag writer, a
hang guard, and the sample bags of bags/ (recorded by the project's recorder from the simulator
node, ``python docs/scripts/make_samples.py``)."""
from __future__ import annotations

import contextlib
import math
import signal
from pathlib import Path

import pytest

from nip_twin import bags
from nip_twin.bags import BagWriter

REPO = Path(__file__).resolve().parents[2]
MSG_DIR = REPO / "nip_twin_msgs" / "msg"
STABLE = REPO / "bags" / "stable_490mpm_1mm"
UNSTABLE = REPO / "bags" / "unstable_480mpm_1mm"


def find_msg(msgtype: str):
    pkg, _, name = msgtype.partition("/msg/")
    p = MSG_DIR / f"{name}.msg"
    return str(p) if pkg == "nip_twin_msgs" and p.exists() else None


def typestore():
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    ts = get_typestore(Stores.ROS2_JAZZY)
    for f in MSG_DIR.glob("*.msg"):
        ts.register(get_types_from_msg(f.read_text(), f"nip_twin_msgs/msg/{f.stem}"))
    return ts


def state_bytes(ts, k: int, x1: float = 1e-6) -> bytes:
    T = ts.types
    Time, Header, NipState = (T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"],
                              T["nip_twin_msgs/msg/NipState"])
    m = NipState(header=Header(stamp=Time(sec=100 + k // 1000, nanosec=(k % 1000) * 1_000_000),
                               frame_id="nip"),
                 x1=x1 * math.cos(0.5 * k), x2=0.0, v1=0.0, v2=0.0, penetration=1e-4,
                 contact_half_width=0.01, contact_force=6e4 + k, contact_lost=False)
    return bytes(ts.serialize_cdr(m, "nip_twin_msgs/msg/NipState"))


QOS = [{"history": "keep_last", "depth": 100, "reliability": "reliable", "durability": "volatile"}]


def write_bag(path, n=500, flush_every=None, close=True):
    ts = typestore()
    w = BagWriter(path, fsync=False)
    d, h = bags.msgdef_for("nip_twin_msgs/msg/NipState", find_msg)
    w.add_topic("/nip/state", "nip_twin_msgs/msg/NipState", d, h, QOS)
    data = []
    for k in range(n):
        b = state_bytes(ts, k)
        data.append(b)
        w.write("/nip/state", 100_000_000_000 + k * 1_000_000, b)
        if flush_every and (k + 1) % flush_every == 0:
            w.flush()
    if close:
        w.close()
    return w, data



@contextlib.contextmanager
def no_hang(seconds: float, what: str):
    """Fail (instead of hanging the suite) if the block runs longer than ``seconds``."""
    def on_alarm(signum, frame):
        raise AssertionError(f"{what}: still running after {seconds:g} s (a hang)")

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)



needs_samples = pytest.mark.skipif(not (STABLE / "metadata.yaml").exists() or
                                   not (UNSTABLE / "metadata.yaml").exists(),
                                   reason="sample bags missing (python docs/scripts/make_samples.py)")
