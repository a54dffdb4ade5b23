"""Running CPU-bound library calls off the event loop, with a time limit.

Calls run in a bounded thread pool (numpy releases the GIL in its kernels).
When the time limit passes, the request is answered with 503 at once and the
call is stopped at its next progress report; so is a call whose client has
disconnected (the dashboard drops superseded requests), which frees its worker.
"""

from __future__ import annotations

import asyncio
import threading
from collections.abc import Awaitable, Callable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

from .errors import ClientGoneError, ComputeTimeoutError

__all__ = ["AbandonedError", "Computer"]

T = TypeVar("T")
Progress = Callable[[int, int], None]


#: How often a waiting request checks whether its client is still there (s).
POLL_S = 0.2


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

    async def run(
        self, function: Callable[[Progress], T], disconnected: Callable[[], Awaitable[bool]] | None = None
    ) -> T:
        """Run ``function(progress)`` in a worker; ``progress`` raises once the call is abandoned.

        ``disconnected`` (``Request.is_disconnected``) is polled while waiting: a call whose client
        has gone is abandoned too.
        """
        abandoned = threading.Event()

        def progress(_done: int, _total: int) -> None:
            if abandoned.is_set():
                raise AbandonedError

        loop = asyncio.get_running_loop()
        future = loop.run_in_executor(self.executor, function, progress)
        deadline = loop.time() + self.time_limit_s
        try:
            if disconnected is None:
                return await asyncio.wait_for(future, timeout=self.time_limit_s)
            while True:
                remaining = deadline - loop.time()
                if remaining <= 0:
                    raise TimeoutError
                done, _ = await asyncio.wait({future}, timeout=min(POLL_S, remaining))
                if done:
                    return future.result()
                if await disconnected():
                    abandoned.set()
                    raise ClientGoneError
        except TimeoutError:
            abandoned.set()
            raise ComputeTimeoutError(self.time_limit_s) from None

    def close(self) -> None:
        with self._lock:
            executor, self._executor = self._executor, None
        if executor is not None:
            executor.shutdown(wait=False, cancel_futures=True)
