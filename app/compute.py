"""Running CPU-bound library calls off the event loop, with a time limit.

Calls run in a bounded thread pool (numpy releases the GIL in its kernels).
When the time limit passes, the request is answered with 503 at once and the
call is stopped at its next progress report.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from .errors import ComputeTimeoutError

__all__ = ["AbandonedError", "Computer"]

T = TypeVar("T")
Progress = Callable[[int, int], None]


class AbandonedError(Exception):
    """Raised inside a computation whose request has given up."""


class Computer:
    """A thread pool with a per-call time limit."""

    def __init__(self, workers: int, time_limit_s: float) -> None:
        self.workers = workers
        self.time_limit_s = time_limit_s
        self._executor: ThreadPoolExecutor | None = None
        self._lock = threading.Lock()

    @property
    def executor(self) -> ThreadPoolExecutor:
        """The pool, created on first use (and again after :meth:`close`)."""
        with self._lock:
            if self._executor is None:
                self._executor = ThreadPoolExecutor(max_workers=self.workers, thread_name_prefix="helidyn-compute")
            return self._executor

    async def run(self, function: Callable[[Progress], T]) -> T:
        """Run ``function(progress)`` in a worker; ``progress`` raises once the call is abandoned."""
        abandoned = threading.Event()

        def progress(_done: int, _total: int) -> None:
            if abandoned.is_set():
                raise AbandonedError

        loop = asyncio.get_running_loop()
        future = loop.run_in_executor(self.executor, function, progress)
        try:
            return await asyncio.wait_for(future, timeout=self.time_limit_s)
        except TimeoutError:
            abandoned.set()
            raise ComputeTimeoutError(self.time_limit_s) from None

    def close(self) -> None:
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
