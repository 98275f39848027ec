"""Worker processes: spawned, single-threaded, ending with the process that started them;
and an ordered map over them (scenes prepared in parallel)."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor


def worker_context():
    """Worker processes are spawned, not forked: a fork of a process whose OpenMP or OpenCV
    thread pools are running can deadlock in the child."""
    import multiprocessing

    return multiprocessing.get_context("spawn")


def single_threaded() -> None:
    """One thread per process for OpenCV, torch and the BLAS under numpy and scipy: worker
    processes share the cores. OpenBLAS's idle threads spin for a while after every call, so
    with its default of one thread per core each worker kept a second core busy doing
    nothing."""
    import cv2
    import torch
    from threadpoolctl import threadpool_limits

    cv2.setNumThreads(1)
    torch.set_num_threads(1)
    threadpool_limits(limits=1)


def init_worker_process() -> None:
    """Set up a pool's worker: single-threaded, and ending with the process that started it."""
    single_threaded()
    exit_with_parent()


def exit_with_parent(interval: float = 0.5) -> None:
    """End this process once its parent is gone: a sweep killed with SIGTERM or SIGKILL
    would otherwise leave its workers running their episodes for nobody."""
    import multiprocessing

    started_by = multiprocessing.parent_process()  # known even if it died before this call
    parent = started_by.pid if started_by is not None else os.getppid()

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(interval)
        os._exit(1)

    threading.Thread(target=watch, name="exit-with-parent", daemon=True).start()


def map_in_workers(fn: Callable, calls: list[tuple], workers: int, **kwargs) -> Iterable:
    """fn(*call, **kwargs) for each call, yielded in order: in this process when `workers` <=
    1, else in a pool of that many spawned, single-threaded worker processes."""
    if workers <= 1:
        yield from (fn(*call, **kwargs) for call in calls)
        return
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=worker_context(), initializer=init_worker_process
    ) as pool:
        for future in [pool.submit(fn, *call, **kwargs) for call in calls]:
            yield future.result()
