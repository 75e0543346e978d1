"""Per-stage wall-clock times of a pipeline (for status replies and `liftnav bench`), thread-safe:
stages run on the main thread, the bus thread and the grid worker."""

import collections
import contextlib
import threading
import time


class StageTimer:
    def __init__(self, window: int = 1000) -> None:
        self._window = window
        self._lock = threading.Lock()
        self._samples_ms: dict[str, collections.deque[float]] = {}

    @contextlib.contextmanager
    def stage(self, name: str):
        started = time.perf_counter()
        try:
            yield
        finally:
            elapsed_ms = (time.perf_counter() - started) * 1000
            with self._lock:
                self._samples_ms.setdefault(name, collections.deque(maxlen=self._window)).append(elapsed_ms)

    def samples_ms(self, name: str) -> list[float]:
        with self._lock:
            return list(self._samples_ms.get(name, ()))

    def clear(self, name: str) -> None:
        with self._lock:
            self._samples_ms.pop(name, None)

    def mean_ms(self) -> dict[str, float]:
        with self._lock:
            return {name: sum(s) / len(s) for name, s in self._samples_ms.items() if s}
