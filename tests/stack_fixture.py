"""Running real service processes for integration and end-to-end tests."""

import contextlib
import json
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass

from liftnav import keys
from liftnav_tools.stack import LocalStack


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
    its output read; also when the block fails (a kill would leave its services running, in
    sessions of their own, for the rest of the test run), and killed only if that does not stop it;
    then its output's tail is printed, for the failure's report."""
    command = [sys.executable, "-m", "liftnav_tools.cli", "up", *args]
    run = UpRun(subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, **popen_kwargs))
    try:
        yield run
        run.process.send_signal(signal.SIGINT)
        run.output, _ = run.process.communicate(timeout=30)
    finally:
        if run.process.poll() is None:  # the block failed: its output goes with the failure's report
            run.process.send_signal(signal.SIGINT)
            try:
                run.output, _ = run.process.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                run.process.kill()
                run.output, _ = run.process.communicate()
            print(f"liftnav up's output, the last 6000 characters:\n{run.output[-6000:]}")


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


def until(predicate, timeout_s: float, what: str, poll_s: float = 0.05):
    """predicate()'s first truthy value, polled; AssertionError naming `what` after timeout_s."""
    deadline = time.monotonic() + timeout_s
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout_s:.0f} s: {what}")
        time.sleep(poll_s)


def statuses(session) -> dict[str, dict]:
    """Every service's status answer, by service name (one instance of each)."""
    replies = [r.ok for r in session.get(keys.STATUS_ALL, timeout=3.0) if r.ok is not None]
    return {json.loads(r.payload.to_bytes())["service"]: json.loads(r.payload.to_bytes()) for r in replies}


def planner_holds(session, robot_id: str, *, objects: int = 0) -> bool:
    """Whether the planner has robot_id's map (and at least `objects` of its registry)."""
    planner = statuses(session).get("planner", {})
    return robot_id in planner.get("maps", {}) and planner.get("objects", {}).get(robot_id, 0) >= objects


def played_and_lifted(client, labels: set[str], *, robot_id: str = "robot1", quiet_s: float = 2.0):
    """A predicate for until(): the robot's pose has not moved for quiet_s (a played stream has
    ended: its stamps are backdated, so the pose's age says nothing) and the labels are lifted."""
    import httpx

    last = {"position": None, "since": time.monotonic()}

    def done() -> bool:
        try:
            robot, objects = client.get(f"/v1/robots/{robot_id}"), client.get(f"/v1/robots/{robot_id}/objects")
        except httpx.HTTPError:
            return False  # not serving yet
        if robot.status_code != 200 or objects.status_code != 200:
            return False  # no pose or registry yet
        if robot.json()["position"] != last["position"]:
            last.update(position=robot.json()["position"], since=time.monotonic())
        return time.monotonic() - last["since"] > quiet_s and labels <= {o["label"] for o in objects.json()}

    return done


def go_to_the(client, label: str, *, robot_id: str = "robot1", lifted_within_s: float = 30.0) -> dict:
    """Once the label is lifted, POST "go to the <label>" for the robot; the goal record (201)."""
    from liftnav_tools.gateway_client import wait_until_lifted

    wait_until_lifted(client, label, timeout_s=lifted_within_s, robot_id=robot_id)
    response = client.post(f"/v1/robots/{robot_id}/goals", json={"query": f"go to the {label}"})
    assert response.status_code == 201, response.text
    return response.json()
