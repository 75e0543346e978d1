"""Live updates for dashboards: `GET /v1/events` is a Server-Sent Events stream of robot poses,
new registry versions, each object's change (appeared, moved, missing, found, removed), goal state
changes and new map versions (event types `pose`, `objects`, `object_change`, `goal`, `map`), each a
JSON object with `robot_id`; `?robot_id=` narrows it to one robot.

Bus callbacks run on Zenoh's threads; the hub hands each event to every client's bounded
asyncio queue on the server's loop (a slow client loses its oldest events, never the server's
memory). Poses are forwarded at most `POSE_RATE_HZ` per robot.
"""

import asyncio
import json
import threading
import time
from collections.abc import AsyncIterator, Callable
from typing import Annotated

from fastapi import APIRouter, Query, Request
from fastapi.sse import EventSourceResponse, ServerSentEvent

from services.gateway.auth import PrincipalDep

POSE_RATE_HZ = 5.0
CLIENT_QUEUE = 256


class EventHub:
    """Thread-safe fan-out of events to every attached client's queue (`clock`, monotonic
    seconds, paces the poses)."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._clients: set[tuple[asyncio.AbstractEventLoop, asyncio.Queue]] = set()
        self._last_pose_s: dict[str, float] = {}
        self.published = 0

    def attach(self, loop: asyncio.AbstractEventLoop) -> asyncio.Queue:
        queue: asyncio.Queue = asyncio.Queue(maxsize=CLIENT_QUEUE)
        with self._lock:
            self._clients.add((loop, queue))
        return queue

    def detach(self, loop: asyncio.AbstractEventLoop, queue: asyncio.Queue) -> None:
        with self._lock:
            self._clients.discard((loop, queue))

    def publish(self, kind: str, data: dict) -> None:
        """Thread-safe: queues the event for every client."""
        if kind == "pose":
            now = self._clock()
            last = self._last_pose_s.get(data["robot_id"], 0.0)
            if now - last < 1.0 / POSE_RATE_HZ:
                return
            self._last_pose_s[data["robot_id"]] = now
        event = (kind, json.dumps(data))
        with self._lock:
            clients = list(self._clients)
            self.published += 1
        for loop, queue in clients:
            try:
                loop.call_soon_threadsafe(_offer, queue, event)
            except RuntimeError:  # the client's loop has closed
                self.detach(loop, queue)


def _offer(queue: asyncio.Queue, event) -> None:
    if queue.full():
        queue.get_nowait()  # the oldest goes
    queue.put_nowait(event)


router = APIRouter(tags=["events"])


@router.get("/v1/events", response_class=EventSourceResponse)
async def read_events(
    request: Request,
    principal: PrincipalDep,
    robot_id: Annotated[str | None, Query(max_length=64, description="only this robot's events")] = None,
) -> AsyncIterator[ServerSentEvent]:
    """Server-Sent Events: `event: pose|objects|object_change|goal|map`, `data: {json}` (of the robots the token
    may see). FastAPI frames them, sends a `: ping` comment after 15 s of silence and stops the
    stream when the client goes."""
    hub: EventHub = request.app.state.events
    loop = asyncio.get_running_loop()
    queue = hub.attach(loop)
    try:
        yield ServerSentEvent(comment="connected")
        while True:
            kind, data = await queue.get()
            about = json.loads(data).get("robot_id")
            if (robot_id is None or about == robot_id) and principal.may_touch(about):
                yield ServerSentEvent(event=kind, raw_data=data)
    finally:
        hub.detach(loop, queue)
