"""The monitor's predictions computed off the sample path, and their cache.

:class:`PredictionWorker` runs :func:`nip_twin.prediction.predict` (about 1-2 s) in a worker
process by default, so the sample path never waits for the GIL (or a thread, or inline for
tests); the latest request wins; results are kept per operating point in a least-recently
used cache; a failed prediction is retried (docs/monitor.md, "Prediction").
"""

from __future__ import annotations

import concurrent.futures
import concurrent.futures.process
import multiprocessing
import os
import threading
import time
from collections import OrderedDict
from typing import Callable, Optional

from .params import NipParameters

__all__ = ["PredictionWorker"]


#: How often a worker process checks that the process that started it is alive [s].
PARENT_CHECK_S = 1.0


def _worker_init(parent_pid: int) -> None:
    """Worker processes ignore SIGINT: Ctrl-C reaches the whole process group, and the
    parent shuts its pool down itself. A worker whose parent died without shutting it down
    (SIGKILL, a crash) exits within PARENT_CHECK_S: the pool's queues stay open in the worker
    itself, so it would otherwise wait for work forever (orphans seen after test runs that
    killed a monitor)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch():
        while True:
            time.sleep(PARENT_CHECK_S)
            if os.getppid() != parent_pid:
                os._exit(0)

    threading.Thread(target=watch, name="nip_predict_parent_watch", daemon=True).start()


def _warm_up() -> bool:
    """First task of a worker process: the imports (scipy, numba-compiled model) take seconds
    on a loaded machine; doing them at start keeps the first prediction fast."""
    from .analysis import continuation, floquet, normal_form, orbits, stability  # noqa: F401

    return True


def _predict_from_mapping(values: dict):
    """Worker-process entry point (a mapping pickles without the derived state)."""
    from .prediction import predict

    return predict(NipParameters.from_mapping(values, base=None))


class PredictionWorker:
    """Computes :func:`nip_twin.prediction.predict` off the caller's thread, one at a time,
    latest request wins.

    Cache: the last ``cache_size`` operating points answered, least recently used evicted
    first (a :meth:`request` or :meth:`lookup` of an entry counts as a use). A failure is
    kept (``lookup`` says "failed" and why) but is not final: a :meth:`request` for the same
    point computes it again once ``retry_after_s`` [s] (``clock`` time) have passed since it
    failed (0: at every request). :class:`nip_twin.monitor.VibrationMonitor` re-requests a
    failed current point at each status report, so a failure is retried without a new
    operating point.

    mode: "process" (default: a spawned worker process, so the computation never holds the
    caller's GIL), "thread", or "inline" (``request`` computes before returning; tests).
    ``predict_fn`` replaces :func:`~nip_twin.prediction.predict` (thread/inline only).
    ``on_ready(params, prediction or None, error or None)`` is called from the worker's
    completion thread.
    """

    def __init__(self, mode: str = "process", predict_fn: Optional[Callable] = None,
                 on_ready: Optional[Callable] = None, cache_size: int = 32,
                 retry_after_s: float = 30.0, clock: Callable[[], float] = time.monotonic):
        if mode not in ("process", "thread", "inline"):
            raise ValueError(f"mode = {mode!r} is not allowed: 'process', 'thread' or 'inline'")
        if mode == "process" and predict_fn is not None:
            raise ValueError("predict_fn needs mode 'thread' or 'inline' (a process runs predict)")
        if not (isinstance(cache_size, int) and cache_size >= 1):
            raise ValueError(f"cache_size = {cache_size!r} is out of range: allowed an integer >= 1")
        if not (retry_after_s >= 0.0):
            raise ValueError(f"retry_after_s = {retry_after_s!r} is out of range: allowed >= 0 s")
        if predict_fn is None:
            from .prediction import predict as predict_fn
        self.mode = mode
        self._fn = predict_fn
        self._on_ready = on_ready
        self._cache_size = cache_size
        self.retry_after_s = float(retry_after_s)
        self._clock = clock
        self._lock = threading.Lock()
        # params -> (Prediction | None, error | None, clock time of the answer); LRU order
        self._cache: OrderedDict = OrderedDict()
        self._wanted: Optional[NipParameters] = None
        self._running: Optional[NipParameters] = None
        self._closed = False
        self.computed = 0
        self.worker_restarts = 0
        if mode == "process":
            self._pool = self._new_process_pool()
        elif mode == "thread":
            self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1,
                                                               thread_name_prefix="nip_predict")
        else:
            self._pool = None

    @staticmethod
    def _new_process_pool():
        # The spawned worker inherits the environment: its harmonic-balance matrices are small,
        # and threaded OpenBLAS made a branch 3-7x slower on the loaded 2-core machine (measured
        # in the worker's place; a user's setting wins). The CLI sets the same default.
        os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
        ctx = multiprocessing.get_context("spawn")   # never fork a process with DDS threads
        pool = concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=ctx, initializer=_worker_init,
                                                    initargs=(os.getpid(),))
        pool.submit(_warm_up)
        return pool

    def _restart_process_pool(self, broken) -> None:
        """Replace a pool whose worker died (killed, out of memory) by a fresh one, once."""
        with self._lock:
            if self._closed or self._pool is not broken:
                return
            self._pool = self._new_process_pool()
            self.worker_restarts += 1
        broken.shutdown(wait=False, cancel_futures=True)

    def _answered(self, params) -> bool:
        """``params`` has an answer that a request should not recompute (lock held); a use."""
        entry = self._cache.get(params)
        if entry is None:
            return False
        self._cache.move_to_end(params)
        return entry[1] is None or self._clock() - entry[2] < self.retry_after_s

    def request(self, params: NipParameters) -> None:
        """Ask for the prediction at ``params`` (returns at once unless mode is "inline")."""
        with self._lock:
            self._wanted = params
            if self._answered(params) or self._running is not None or self._closed:
                return
            self._running = params
        self._launch(params)

    def _launch(self, params: NipParameters, attempt: int = 1) -> None:
        if self._pool is None:
            try:
                res = (self._fn(params), None)
            except Exception as exc:  # noqa: BLE001 - reported in the status
                res = (None, f"{type(exc).__name__}: {exc}")
            self._finish(params, res)
            return
        pool = self._pool
        try:
            if self.mode == "process":
                fut = pool.submit(_predict_from_mapping, params.to_mapping())
            else:
                fut = pool.submit(self._fn, params)
        except concurrent.futures.process.BrokenProcessPool:
            fut = concurrent.futures.Future()          # handled below like a death mid-way
            fut.set_exception(concurrent.futures.process.BrokenProcessPool("the worker process died"))
        except RuntimeError as exc:                    # shut down (closing): not computed
            self._finish(params, (None, f"not computed: {exc}"))
            return

        def done(f, params=params, pool=pool):
            try:
                res = (f.result(), None)
            except concurrent.futures.CancelledError:
                res = (None, "cancelled")
            except concurrent.futures.process.BrokenProcessPool as exc:
                # The worker was killed (OOM killer, a signal): a fresh worker, and one more try.
                self._restart_process_pool(pool)
                if attempt < 2 and not self._closed:
                    self._launch(params, attempt + 1)
                    return
                res = (None, f"the prediction worker process died twice ({exc})")
            except Exception as exc:  # noqa: BLE001
                res = (None, f"{type(exc).__name__}: {exc}")
            self._finish(params, res)
        fut.add_done_callback(done)

    def _finish(self, params, res) -> None:
        with self._lock:
            self._cache[params] = (*res, self._clock())
            self._cache.move_to_end(params)
            while len(self._cache) > self._cache_size:
                self._cache.popitem(last=False)
            self.computed += 1
            self._running = None
            nxt = self._wanted if (self._wanted is not None and self._wanted != params
                                   and not self._answered(self._wanted) and not self._closed) else None
            if nxt is not None:
                self._running = nxt
        if self._on_ready is not None:
            self._on_ready(params, *res)
        if nxt is not None:
            self._launch(nxt)

    def lookup(self, params: Optional[NipParameters] = None):
        """(prediction or None, state, error or None) for ``params`` (default: the last
        requested); state is "none" (nothing requested), "pending", "ready" or "failed"."""
        with self._lock:
            p = self._wanted if params is None else params
            if p is None:
                return None, "none", None
            if p not in self._cache:
                return None, "pending", None
            self._cache.move_to_end(p)
            pred, err, _ = self._cache[p]
        return (pred, "ready", None) if err is None else (None, "failed", err)

    def wait(self, timeout: float = 60.0) -> bool:
        """Block until the last request is answered (True) or ``timeout`` [s] passes."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.lookup()[1] in ("ready", "failed", "none"):
                return True
            time.sleep(0.01)
        return False

    def close(self) -> None:
        with self._lock:
            self._closed = True
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
