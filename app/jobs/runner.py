"""Running jobs in the background: a dispatcher thread, one thread per running job.

A job thread sends the job's unfinished cases to the executor (a local process pool by
default, or Dask) and commits each chunk of finished cases as it arrives.  At most
``max_running`` jobs run at once; the others wait in the queue, oldest first.  At start, jobs
that a dead or stopped server left running become ``interrupted``, and with ``resume`` they go
back in the queue at once; their finished cases are not computed again.
"""

from __future__ import annotations

import json
import logging
import threading
from collections.abc import Callable

from helidyn.batch import BatchExecutor, JobSpec, make_executor

from ..settings import Settings
from .store import ACTIVE, RESUMABLE, JobRecord, JobStore

__all__ = ["JobRunner", "executor_factory"]

log = logging.getLogger("helidyn.jobs")


def executor_factory(settings: Settings) -> Callable[[], BatchExecutor]:
    """Build the configured executor (called on the first job, in a job thread)."""

    def build() -> BatchExecutor:
        return make_executor(settings.executor, settings.dask_scheduler, settings.batch_workers)

    return build


class JobRunner:
    """Runs the queued jobs of a :class:`JobStore`."""

    def __init__(self, store: JobStore, build_executor: Callable[[], BatchExecutor], max_running: int = 2) -> None:
        self.store = store
        self.max_running = max(1, max_running)
        self._build_executor = build_executor
        self._executor: BatchExecutor | None = None
        self._executor_lock = threading.Lock()
        self._lock = threading.Lock()
        self._active: dict[str, tuple[threading.Thread, threading.Event]] = {}
        self._wake = threading.Event()
        self._armed = False
        self._stopping = threading.Event()
        self._dispatcher: threading.Thread | None = None

    # ------------------------------------------------------------------ life cycle
    @property
    def started(self) -> bool:
        return self._dispatcher is not None and self._dispatcher.is_alive()

    def start(self, resume: bool) -> None:
        """Mark jobs left running as interrupted; with ``resume``, queue them and run the queue now."""
        with self._lock:
            if self.started:
                return
            self._stopping.clear()
            interrupted = self.store.mark_interrupted()
            if interrupted:
                log.warning("jobs interrupted by the last stop: %s", ", ".join(interrupted))
            if resume:
                for job_id in self.store.interrupted():
                    self.store.requeue(job_id, only_if=("interrupted",))
            self._armed = resume
            self._dispatcher = threading.Thread(target=self._dispatch, name="helidyn-jobs", daemon=True)
            self._dispatcher.start()

    def stop(self, timeout_s: float = 10.0) -> None:
        """Stop every job (running ones become ``interrupted``), then the workers."""
        with self._lock:
            self._stopping.set()
            active = list(self._active.values())
            dispatcher, self._dispatcher = self._dispatcher, None
        self._wake.set()
        for _, stop in active:
            stop.set()
        for thread, _ in active:
            thread.join(timeout_s)
        if dispatcher is not None:
            dispatcher.join(timeout_s)
        with self._executor_lock:
            executor, self._executor = self._executor, None
        if executor is not None:
            executor.close()
        self.store.mark_interrupted()  # any job thread that did not finish in time

    def wake(self) -> None:
        """Look at the queue now (after a submission or a resume)."""
        self._armed = True
        self._wake.set()

    # ------------------------------------------------------------------ commands
    def cancel(self, job_id: str) -> JobRecord | None:
        """Cancel a queued, running or interrupted job (its finished cases stay)."""
        self.store.set_status(job_id, "cancelled", only_if=(*ACTIVE, "interrupted"), finished=True)
        with self._lock:
            entry = self._active.get(job_id)
        if entry is not None:
            entry[1].set()
        return self.store.get(job_id)

    def resume(self, job_id: str) -> bool:
        """Queue an interrupted, cancelled or failed job again; False if its status does not allow it."""
        moved = self.store.requeue(job_id, only_if=RESUMABLE)
        if moved:
            self.wake()
        return moved

    def running(self) -> list[str]:
        with self._lock:
            return list(self._active)

    # ------------------------------------------------------------------ internals
    def _executor_instance(self) -> BatchExecutor:
        with self._executor_lock:
            if self._executor is None:
                self._executor = self._build_executor()
            return self._executor

    def _dispatch(self) -> None:
        while not self._stopping.is_set():
            self._wake.wait(timeout=1.0)
            self._wake.clear()
            if self._stopping.is_set() or not self._armed:
                continue
            try:
                self._start_queued()
            except Exception:  # the store is unreadable: try again on the next wake
                log.exception("job dispatch failed")

    def _start_queued(self) -> None:
        with self._lock:
            for job_id in [j for j, (thread, _) in self._active.items() if not thread.is_alive()]:
                del self._active[job_id]
            free = self.max_running - len(self._active)
            if free <= 0 or self._stopping.is_set():
                return
            for job_id in self.store.queued(free + len(self._active)):
                if job_id in self._active or len(self._active) >= self.max_running:
                    continue
                stop = threading.Event()
                thread = threading.Thread(
                    target=self._run, args=(job_id, stop), name=f"helidyn-job-{job_id[:8]}", daemon=True
                )
                self._active[job_id] = (thread, stop)
                thread.start()

    def _run(self, job_id: str, stop: threading.Event) -> None:
        try:
            run = self.store.start_run(job_id)
            if run is None:  # cancelled before it started
                return
            self._run_claimed(job_id, run, stop)
        except Exception as error:
            log.exception("job %s failed", job_id)
            self.store.set_status(job_id, "failed", only_if=("running",), error=str(error), finished=True)
        finally:
            with self._lock:
                self._active.pop(job_id, None)
            self._wake.set()

    def _run_claimed(self, job_id: str, run: int, stop: threading.Event) -> None:
        text = self.store.spec(job_id)
        if text is None:
            return
        spec = JobSpec.from_dict(json.loads(text), max_cases=None)
        finished = self.store.finished_indices(job_id)
        todo = [index for index in range(spec.total) if index not in finished]
        if todo:
            executor = self._executor_instance()
            for records in executor.run(spec, todo, stop=stop.is_set):
                self.store.record(job_id, run, records)
                if stop.is_set():
                    break
        if stop.is_set():
            if self._stopping.is_set():
                self.store.set_status(job_id, "interrupted", only_if=("running",))
            return  # cancelled: cancel() has set the status
        job = self.store.get(job_id)
        if job is not None and job.done + job.failed >= job.total:
            self.store.set_status(job_id, "done", only_if=("running",), finished=True)
        else:
            missing = None if job is None else job.total - job.done - job.failed
            self.store.set_status(
                job_id, "failed", only_if=("running",), error=f"{missing} cases were not computed", finished=True
            )
