"""Start-up and lifecycle helpers shared by the nodes.

* :func:`create_node`: ``main()``'s construction step: a refused parameter or an unreadable
  bag becomes one line on stderr and exit status 2, never a traceback;
* :class:`LoopThread`: the publishing loop (simulator, replay) on a daemon thread, stopped
  through an event;
* :func:`wait_for_subscribers`: samples published on a volatile topic before DDS has matched
  a subscriber reach no one; a node that must not lose its first messages waits first.
"""

from __future__ import annotations

import sys
import threading
import time

import rclpy
from rclpy.exceptions import ParameterException

from nip_twin.bags import BagError

__all__ = ["create_node", "LoopThread", "wait_for_subscribers"]


def create_node(prog: str, factory):
    """``factory()``, or None after printing why it was refused (``prog: message``; a
    ParameterError is a ValueError) and shutting rclpy down: ``main()`` then returns 2."""
    try:
        return factory()
    except (ValueError, ParameterException, BagError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


class LoopThread:
    """Mixin for a node whose ``_run`` loop runs on a daemon thread until ``_stop`` is set:
    call ``_init_loop(name)`` in ``__init__``; ``start()`` / ``stop()`` then drive it."""

    def _init_loop(self, name: str) -> None:
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout_s)


def wait_for_subscribers(publishers: dict, n: int, timeout_s: float, stop: threading.Event, logger) -> None:
    """Block until each publisher in ``publishers`` (topic name -> rclpy Publisher) has at
    least ``n`` matched subscriptions, ``stop`` is set, or ``timeout_s`` [s] has passed (then
    a warning names the topics still short). ``n <= 0``: return at once."""
    if n <= 0:
        return
    logger.info(f"waiting for {n} subscriber(s) on {', '.join(repr(t) for t in publishers)} "
                f"(up to {timeout_s:g} s)")
    end = time.monotonic() + timeout_s
    while not stop.is_set():
        short = {t: p.get_subscription_count() for t, p in publishers.items() if p.get_subscription_count() < n}
        if not short:
            return
        if time.monotonic() > end:
            logger.warning(f"starting without {n} subscriber(s) on {short} after {timeout_s:g} s")
            return
        stop.wait(0.01)
