"""The planning grid's own thread: every change to the grid (fused blocks folded in, the body's
space cleared, rays carved) runs there, in order, while the mapper's thread goes on fusing
frames (numpy and scipy release the GIL)."""

import concurrent.futures

from liftnav.service_runtime import handle_safely
from services.mapper.stage_timer import StageTimer


class GridWorker:
    def __init__(self, timer: StageTimer) -> None:
        self.timer = timer
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="planning-grid")
        self._pending: concurrent.futures.Future | None = None

    def submit(self, stage: str, function, *args) -> concurrent.futures.Future:
        """Queues function(*args), timed as `stage`; an exception is logged, never raised here."""

        def job():
            with self.timer.stage(stage):
                function(*args)

        self._pending = self._executor.submit(handle_safely, lambda _: job(), None, what=f"a {stage} job")
        return self._pending

    def busy(self) -> bool:
        """Whether the last job queued has not finished."""
        return self._pending is not None and not self._pending.done()

    def close(self) -> None:
        self._executor.shutdown(wait=True)
