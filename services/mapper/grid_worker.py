"""The planning grid's own thread: every change to the grid (fused blocks folded in, the body's
space cleared, rays carved) runs there, in order, while the mapper's thread goes on fusing
frames (numpy releases the GIL). The grid's compiled kernels keep it, on purpose: built `nogil`,
they ran beside the integration on the 2 cores here and made both slower (a floor's frames/s
50 -> 38, its grid update p95 0.74 -> 1.09 s, two frames over 100 ms)."""

import concurrent.futures

from liftnav.service_runtime import handle_safely
from services.mapper.stage_timer import StageTimer


class GridWorker:
    def __init__(self, timer: StageTimer) -> None:
        self.timer = timer
        self._executor = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="planning-grid")
        self._pending: dict[str, concurrent.futures.Future] = {}  # each stage's last job

    def submit(self, stage: str, function, *args) -> concurrent.futures.Future:
        """Queues function(*args), timed as `stage`; an exception is logged, never raised here."""

        def job():
            with self.timer.stage(stage):
                function(*args)

        self._pending[stage] = self._executor.submit(handle_safely, lambda _: job(), None, what=f"a {stage} job")
        return self._pending[stage]

    def busy(self, stage: str) -> bool:
        """Whether the last job of this stage has not finished (queued or running). Per stage: the
        body job every frame queues must not make the map's publication wait for ever (the
        published version froze while frames kept arriving)."""
        pending = self._pending.get(stage)
        return pending is not None and not pending.done()

    def close(self) -> None:
        self._executor.shutdown(wait=True)
