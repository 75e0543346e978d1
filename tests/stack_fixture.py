"""Running real service processes for integration and end-to-end tests."""

import contextlib
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from liftnav.stack import LocalStack


@contextlib.contextmanager
def running_stack(tmp_path, services, **kwargs):
    """A LocalStack of the given services; their logs are printed at teardown (pytest shows them
    when a test fails)."""
    stack = LocalStack(log_dir=tmp_path / "logs", services=services, **kwargs)
    try:
        stack.start()
        yield stack
    finally:
        stack.stop()
        for name in stack.processes:
            print(f"----- {name} log -----\n{stack.log_tail(name, lines=60)}")


@dataclass
class UpRun:
    process: subprocess.Popen
    output: str = ""


@contextlib.contextmanager
def liftnav_up(args: list[str], **popen_kwargs):
    """`liftnav up ARGS` as a user runs it, stopped with Ctrl-C (SIGINT) when the block ends and
    its output read; killed if the block fails."""
    command = [sys.executable, "-m", "liftnav.cli", "up", *args]
    run = UpRun(subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **popen_kwargs))
    try:
        yield run
        run.process.send_signal(signal.SIGINT)
        run.output, _ = run.process.communicate(timeout=30)
    finally:
        if run.process.poll() is None:
            run.process.kill()


class Collector:
    """Collects decoded messages from a subscription, thread-safe."""

    def __init__(self) -> None:
        self.items = []
        self._lock = threading.Lock()

    def __call__(self, _key, message) -> None:
        with self._lock:
            self.items.append(message)

    def wait_for(self, count: int, timeout_s: float) -> list:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if len(self.items) >= count:
                    break
            time.sleep(0.05)
        with self._lock:
            return list(self.items)
