"""Where a service's Python memory goes, for a process whose memory grows.

With LIFTNAV_TRACEMALLOC=1 a service traces its allocations (tracemalloc, 10 frames) and, on each
SIGUSR1, logs the allocation sites that grew most since the previous signal (the first signal:
since start). Tracing costs time and memory: leave it off in production.
"""

import logging
import os
import signal
import tracemalloc

log = logging.getLogger(__name__)
TOP = 12


def install_if_asked() -> bool:
    if os.environ.get("LIFTNAV_TRACEMALLOC", "") != "1":
        return False
    tracemalloc.start(10)
    previous = [tracemalloc.take_snapshot()]

    def on_signal(_signum, _frame) -> None:
        snapshot = tracemalloc.take_snapshot()
        growth = snapshot.compare_to(previous[0], "traceback")[:TOP]
        previous[0] = snapshot
        traced_mb = tracemalloc.get_traced_memory()[0] / 1e6
        lines = [f"traced {traced_mb:.1f} MB; the sites that grew most since the last probe:"]
        for stat in growth:
            innermost = list(stat.traceback)[-4:][::-1]  # a traceback runs from the oldest frame
            frames = " <- ".join(f"{f.filename.rsplit('/', 2)[-1]}:{f.lineno}" for f in innermost)
            lines.append(f"  {stat.size_diff / 1e6:+8.2f} MB {stat.count_diff:+7d} blocks  {frames}")
        log.info("\n".join(lines))

    signal.signal(signal.SIGUSR1, on_signal)
    log.info("tracing allocations: send SIGUSR1 for the sites that grew")
    return True
