"""Per-stage wall-clock times of a pipeline (for status replies and `liftnav bench`)."""

import collections
import contextlib
import time


class StageTimer:
    def __init__(self, window: int = 1000) -> None:
        self.samples_ms: dict[str, collections.deque[float]] = collections.defaultdict(
            lambda: collections.deque(maxlen=window)
        )

    @contextlib.contextmanager
    def stage(self, name: str):
        started = time.perf_counter()
        try:
            yield
        finally:
            self.samples_ms[name].append((time.perf_counter() - started) * 1000)

    def mean_ms(self) -> dict[str, float]:
        return {name: sum(s) / len(s) for name, s in self.samples_ms.items() if s}
