"""Client-side helpers for the gateway's REST API and event stream, shared by the demo, the
benchmarks and the end-to-end tests."""

import json
import threading
import time
from collections.abc import Callable

import httpx

MAP_SLICES_SETTLE_S = 1.0  # the mapper publishes slices at 2 Hz: the last ones land within this


def wait_for_label(client: httpx.Client, label: str, timeout_s: float, *, robot_id: str) -> None:
    """Polls the gateway until the robot's registry holds an object of the label."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        response = client.get(f"/v1/robots/{robot_id}/objects")
        if response.status_code == 200 and any(o["label"] == label for o in response.json()):
            return
        time.sleep(0.5)
    raise TimeoutError(f"no {label} in the registry after {timeout_s:.0f} s")


def wait_until_lifted(client: httpx.Client, label: str, timeout_s: float, *, robot_id: str) -> None:
    """After a stream was played: the label lifted and the last map slices landed."""
    wait_for_label(client, label, timeout_s, robot_id=robot_id)
    time.sleep(MAP_SLICES_SETTLE_S)


def follow_events(
    base_url: str,
    on_event: Callable[[str, dict], None],
    stop: threading.Event,
    *,
    token: str,
    robot_id: str | None = None,
    on_connected: Callable[[], None] | None = None,
) -> None:
    """Reads /v1/events, calling on_event(kind, data) per event, until stop is set, and
    on_connected() once the gateway has accepted the stream. The stream ending because the
    gateway went away after stop was set is no error."""
    params = {} if robot_id is None else {"robot_id": robot_id}
    headers = {"Authorization": f"Bearer {token}"}
    with httpx.Client(base_url=base_url, headers=headers, timeout=httpx.Timeout(5.0, read=30.0)) as client:
        try:
            with client.stream("GET", "/v1/events", params=params) as response:
                response.raise_for_status()
                kind = None
                for line in response.iter_lines():
                    if line == ": connected" and on_connected is not None:
                        on_connected()
                    if line.startswith("event: "):
                        kind = line[len("event: ") :]
                    elif line.startswith("data: "):
                        on_event(kind, json.loads(line[len("data: ") :]))
                    if stop.is_set():
                        return
        except httpx.HTTPError:
            if not stop.is_set():
                raise
