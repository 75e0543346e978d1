"""The supervisor's restart policy on real processes, timed by a clock the test drives: back-off
doubling per exit in a row, capped, and reset by a healthy run."""

import subprocess
import sys
import threading

from liftnav.service_runtime import CANNOT_START_EXIT_CODE
from liftnav.supervision import InstanceRecord, RestartPolicy, Supervisor


class SteppedClock:
    """Seconds that pass only when the test says so."""

    def __init__(self, now_s: float = 100.0) -> None:
        self.now_s = now_s

    def __call__(self) -> float:
        return self.now_s


def test_backoff_doubles_per_exit_in_a_row_up_to_the_cap():
    policy = RestartPolicy(initial_backoff_s=0.5, max_backoff_s=3.0)
    assert [policy.backoff_s(n) for n in range(1, 6)] == [0.5, 1.0, 2.0, 3.0, 3.0]


def crashed() -> subprocess.Popen:
    """A real process that has exited with code 3."""
    process = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    process.wait()
    return process


def test_a_crashing_process_is_restarted_after_doubling_waits_and_reported():
    clock = SteppedClock()
    spawned_at_s = []

    def spawn(_name: str) -> subprocess.Popen:
        spawned_at_s.append(clock.now_s)
        return crashed()

    records = {"lifter": InstanceRecord(service="lifter", robot_id="robot1", process=crashed(), started_s=clock.now_s)}
    policy = RestartPolicy(initial_backoff_s=0.25, max_backoff_s=1.0, healthy_after_s=60)
    supervisor = Supervisor(records, spawn, policy, clock=clock)
    supervisor.step()  # sees the exit at 100.0: back off 0.25 s
    report = supervisor.describe()["instances"]["lifter"]
    assert (report["state"], report["restart_in_s"], report["last_exit_code"]) == ("backing_off", 0.25, 3)
    while len(spawned_at_s) < 4:
        clock.now_s += 0.125
        supervisor.step()
    # Each restart is seen exited at the next step (0.125 s later), then waits 0.25, 0.5, 1.0, 1.0 s.
    assert spawned_at_s == [100.25, 100.875, 102.0, 103.125]
    report = supervisor.describe()["instances"]["lifter"]
    assert report["restarts"] == 4 and report["pid"] == records["lifter"].process.pid


def test_a_process_that_cannot_start_with_its_settings_is_left_failed_not_restarted():
    clock = SteppedClock()
    cannot = subprocess.Popen([sys.executable, "-c", f"raise SystemExit({CANNOT_START_EXIT_CODE})"])
    cannot.wait()
    spawned = []
    records = {"detector": InstanceRecord(service="detector", robot_id="robot1", process=cannot, started_s=clock.now_s)}
    supervisor = Supervisor(records, lambda name: spawned.append(name) or crashed(), RestartPolicy(), clock=clock)
    for _ in range(5):
        supervisor.step()
        clock.now_s += 60
    report = supervisor.describe()["instances"]["detector"]
    assert spawned == [] and (report["state"], report["last_exit_code"]) == ("failed", CANNOT_START_EXIT_CODE)


def test_a_run_longer_than_healthy_after_resets_the_backoff():
    clock = SteppedClock()
    record = InstanceRecord(service="planner", robot_id="*", process=crashed(), exits_in_a_row=4, started_s=clock.now_s)
    clock.now_s += 120  # it had run two minutes
    supervisor = Supervisor({"planner": record}, lambda _: crashed(), RestartPolicy(initial_backoff_s=0.5), clock=clock)
    supervisor.step()
    assert record.state == "backing_off" and record.exits_in_a_row == 1
    assert supervisor.describe()["instances"]["planner"]["restart_in_s"] == 0.5


def test_the_watch_thread_restarts_until_stopped_and_never_after():
    restarted = threading.Event()

    def spawn(_name: str) -> subprocess.Popen:
        restarted.set()
        return subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])

    records = {"mapper": InstanceRecord(service="mapper", robot_id="robot1", process=crashed())}
    supervisor = Supervisor(records, spawn, RestartPolicy(initial_backoff_s=0.01), poll_s=0.01)
    supervisor.start()
    try:
        assert restarted.wait(timeout=10), "the watch thread never restarted the process"
    finally:
        supervisor.stop()
        records["mapper"].process.kill()
    assert not supervisor._thread.is_alive() and records["mapper"].restarts == 1
