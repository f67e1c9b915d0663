"""Start-up helper shared by the publishing nodes (simulator, replay).

Samples published on a volatile topic before DDS has matched a subscriber reach no one; a
node that must not lose its first messages waits for its subscribers first.
"""

from __future__ import annotations

import threading
import time

__all__ = ["wait_for_subscribers"]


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
