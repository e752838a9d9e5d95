"""A process pool for the command line's parallel work (co-design starts; sweeps use the same rules).

Workers are started afresh (``spawn``: no inherited locks, files or signal handlers), ignore the
terminal's signals (the command handles them and cancels what has not started), and exit within
a second when the command's process dies, so a SIGKILL leaves no orphan.
"""
from __future__ import annotations

import os
import time


def process_pool(workers: int):
    """A ``concurrent.futures.ProcessPoolExecutor`` of ``workers`` processes (module docstring)."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    return ProcessPoolExecutor(int(workers), mp_context=mp.get_context("spawn"), initializer=_worker_start,
                               initargs=(os.getpid(),))


def _worker_start(parent: int) -> None:
    import signal
    import threading

    from .atomic import SIGNALS

    for s in SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, args=(parent,), daemon=True, name="exit-with-parent").start()


def _exit_with_parent(parent: int) -> None:  # pragma: no cover - runs in a worker
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


__all__ = ["process_pool"]
