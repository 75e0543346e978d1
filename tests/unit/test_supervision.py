"""The supervisor's restart policy on real processes: back-off doubling per exit in a row, capped,
and reset by a healthy run."""

import subprocess
import sys
import time

from liftnav.supervision import InstanceRecord, RestartPolicy, Supervisor


def test_backoff_doubles_per_exit_in_a_row_up_to_the_cap():
    policy = RestartPolicy(initial_backoff_s=0.5, max_backoff_s=3.0)
    assert [policy.backoff_s(n) for n in range(1, 6)] == [0.5, 1.0, 2.0, 3.0, 3.0]


def crashing() -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])


def test_a_crashing_process_is_restarted_with_growing_waits_and_reported():
    spawned_at = []

    def spawn(_name: str) -> subprocess.Popen:
        spawned_at.append(time.monotonic())
        return crashing()

    records = {"lifter": InstanceRecord(service="lifter", robot_id="robot1", process=crashing())}
    supervisor = Supervisor(records, spawn, RestartPolicy(initial_backoff_s=0.2, healthy_after_s=60), poll_s=0.01)
    started = time.monotonic()
    supervisor.start()
    try:
        deadline = time.monotonic() + 10
        while len(spawned_at) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        supervisor.stop()
    count = len(spawned_at)
    time.sleep(0.3)
    assert len(spawned_at) == count, "restarted after stop()"
    waits = [b - a for a, b in zip([started, *spawned_at], spawned_at)]
    # Each wait: the process's run (a Python start, ~50 ms) plus 0.2, 0.4, 0.8 s of back-off.
    for wait, backoff in zip(waits, (0.2, 0.4, 0.8)):
        assert backoff <= wait < backoff + 1.0, waits
    report = supervisor.describe()["instances"]["lifter"]
    assert report["restarts"] == count and report["last_exit_code"] == 3
    assert report["state"] in ("running", "backing_off") and report["pid"] == records["lifter"].process.pid


def test_a_run_longer_than_healthy_after_resets_the_backoff():
    record = InstanceRecord(service="planner", robot_id="*", process=crashing(), exits_in_a_row=4)
    record.process.wait()
    record.started_s -= 120  # it had run two minutes
    supervisor = Supervisor({"planner": record}, lambda _: crashing(), RestartPolicy(initial_backoff_s=0.5))
    supervisor._step("planner", record)
    assert record.state == "backing_off" and record.exits_in_a_row == 1
    assert 0.4 < supervisor.describe()["instances"]["planner"]["restart_in_s"] <= 0.5
