"""Supervision of the stack's service processes: one that exits is started again after a back-off
that doubles with each exit in a row (0.5 s, 1 s, 2 s, … at most 30 s) and falls back to the first
step once a run has lasted `healthy_after_s`. One that exits with CANNOT_START_EXIT_CODE could not
start with its settings (its log's last line says why): it is left `failed`, not started again
unchanged to fail the same way. What it did is answered on the bus as the status of service
`supervisor` (/v1/services shows each instance's restarts and state from it).
"""

import logging
import subprocess
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from liftnav.service_runtime import CANNOT_START_EXIT_CODE

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RestartPolicy:
    initial_backoff_s: float = 0.5
    max_backoff_s: float = 30.0
    factor: float = 2.0
    healthy_after_s: float = 60.0

    def backoff_s(self, exits_in_a_row: int) -> float:
        """The wait before the restart that follows the n-th exit in a row (n ≥ 1)."""
        return min(self.max_backoff_s, self.initial_backoff_s * self.factor ** (exits_in_a_row - 1))


@dataclass
class InstanceRecord:
    service: str
    robot_id: str
    process: subprocess.Popen
    started_s: float = field(default_factory=time.monotonic)
    state: str = "running"  # running | backing_off | failed (could not start with its settings)
    restarts: int = 0
    exits_in_a_row: int = 0
    last_exit_code: int | None = None
    restart_at_s: float | None = None

    def as_dict(self, now_s: float) -> dict:
        return {
            "service": self.service,
            "robot_id": self.robot_id,
            "pid": self.process.pid,
            "state": self.state,
            "restarts": self.restarts,
            "last_exit_code": self.last_exit_code,
            "restart_in_s": None if self.restart_at_s is None else round(max(0.0, self.restart_at_s - now_s), 2),
        }


class Supervisor:
    """Watches processes[instance] from its own thread; spawn(instance) starts one again and
    returns its new process. `clock` (seconds, monotonic) times the back-offs: tests drive it."""

    def __init__(
        self,
        records: dict[str, InstanceRecord],
        spawn: Callable[[str], subprocess.Popen],
        policy: RestartPolicy | None = None,
        poll_s: float = 0.1,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.records = records
        self.policy = policy or RestartPolicy()
        self._spawn = spawn
        self._poll_s = poll_s
        self._clock = clock
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="supervisor", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """No restart after this returns."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()

    def describe(self) -> dict:
        now = self._clock()
        with self._lock:
            return {"instances": {name: record.as_dict(now) for name, record in self.records.items()}}

    def _watch(self) -> None:
        while not self._stop.wait(self._poll_s):
            self.step()

    def step(self) -> None:
        """One look at every instance (the watch thread's, every poll_s)."""
        with self._lock:
            for name, record in self.records.items():
                self._step(name, record)

    def _step(self, name: str, record: InstanceRecord) -> None:
        now = self._clock()
        if record.state == "running" and record.process.poll() == CANNOT_START_EXIT_CODE:
            record.state, record.last_exit_code = "failed", CANNOT_START_EXIT_CODE
            if record.restarts:  # at the stack's start, the stack has said why (LocalStack.start_failures)
                log.error("%s could not start again with its settings (its log says why); not restarting it", name)
        elif record.state == "running" and record.process.poll() is not None:
            healthy = now - record.started_s >= self.policy.healthy_after_s
            record.exits_in_a_row = 1 if healthy else record.exits_in_a_row + 1
            record.last_exit_code = record.process.returncode
            delay = self.policy.backoff_s(record.exits_in_a_row)
            record.state, record.restart_at_s = "backing_off", now + delay
            log.warning("%s exited with code %s; restarting it in %.1f s", name, record.last_exit_code, delay)
        elif record.state == "backing_off" and now >= record.restart_at_s:
            record.process = self._spawn(name)
            record.state, record.restart_at_s, record.started_s = "running", None, now
            record.restarts += 1
            log.warning("%s restarted (pid %d, restart %d)", name, record.process.pid, record.restarts)
