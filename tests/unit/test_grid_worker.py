"""The planning grid's worker thread: a stage is busy only while its own last job has not run, so
the body job every frame queues never holds back the map's publication (the published map
version must not freeze while frames keep arriving), and jobs run in the order they came."""

import threading

from services.mapper.grid_worker import GridWorker
from services.mapper.stage_timer import StageTimer


def test_a_pending_body_job_does_not_make_slicing_wait_and_jobs_keep_their_order():
    worker = GridWorker(StageTimer())
    release, ran = threading.Event(), []
    try:
        worker.submit("body", lambda: (release.wait(5), ran.append("body")))
        worker.submit("carve", ran.append, "carve")
        assert worker.busy("body") and worker.busy("carve") and not worker.busy("slicing")
        slicing = worker.submit("slicing", ran.append, "slicing")
        assert worker.busy("slicing")
        release.set()
        slicing.result(timeout=5)
        assert ran == ["body", "carve", "slicing"] and not worker.busy("body") and not worker.busy("slicing")
    finally:
        release.set()
        worker.close()
