"""Step-by-step progress of a design run on stderr, with a bar where a step is long (tqdm)."""
from __future__ import annotations

import sys
import threading
import time


class Progress:
    """Step-by-step progress on a stream (stderr), with a bar where a step is long (tqdm)."""

    def __init__(self, total: int, stream=None, enabled: bool = True) -> None:
        self.total = total
        self.stream = sys.stderr if stream is None else stream
        self.enabled = enabled
        # bars redraw in place: only on a terminal (a log or a pipe gets the step lines alone)
        self.bars = enabled and bool(getattr(self.stream, "isatty", lambda: False)())
        self.k = 0
        self.timings: dict[str, float] = {}

    def _say(self, text: str) -> None:
        if self.enabled:
            print(text, file=self.stream, flush=True)

    def step(self, label: str):
        prog = self

        class _Step:
            def __enter__(self_):
                prog.k += 1
                self_.t0 = time.perf_counter()
                prog._say(f"[{prog.k}/{prog.total}] {label} ...")
                return self_

            def __exit__(self_, exc_type, exc, tb):
                dt = time.perf_counter() - self_.t0
                prog.timings[label] = dt
                if exc_type is None:
                    prog._say(f"[{prog.k}/{prog.total}] {label}: done in {dt:.1f} s")
                return False

        return _Step()

    def bar(self, iterable, desc: str, total: int | None = None):
        """tqdm over ``iterable`` (silent when progress is off)."""
        from tqdm import tqdm

        return tqdm(iterable, desc=f"      {desc}", total=total, file=self.stream, disable=not self.bars,
                    leave=False, mininterval=0.3, dynamic_ncols=True)

    def ticking(self, desc: str):
        """A bar counting the seconds of a long call that reports nothing itself (e.g. tuning)."""
        prog = self

        class _Tick:
            def __enter__(self_):
                from tqdm import tqdm

                self_.stop = threading.Event()
                self_.bar = tqdm(desc=f"      {desc}", total=None, unit="s", file=prog.stream,
                                 disable=not prog.bars, leave=False, bar_format="{desc}: {elapsed} elapsed")
                self_.thread = threading.Thread(target=self_.run, daemon=True)
                self_.thread.start()
                return self_

            def run(self_):
                while not self_.stop.wait(0.5):
                    self_.bar.refresh()

            def __exit__(self_, *exc):
                self_.stop.set()
                self_.thread.join()
                self_.bar.close()
                return False

        return _Tick()
