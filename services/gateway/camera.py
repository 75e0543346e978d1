"""The robots' live camera for the dashboard: the latest colour image of a robot's RGB-D stream.

A robot's stream is subscribed to only while someone looks at it: the first request for a robot
declares its subscriber, and one that nobody asked for in IDLE_S is undeclared, so a gateway on
another machine does not pull every robot's frames (a 640 x 480 stream is megabytes a second)
for a page nobody has open. Frames are kept as they came, undecoded; a request decodes one (a
malformed one is logged, counted as dropped and not shown).
"""

import threading
import time

import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, decode_or_drop
from liftnav.messages import RGBDFrame

IDLE_S = 15.0  # a subscriber nobody asked for in this long is undeclared
FIRST_FRAME_WAIT_S = 1.0  # a first request waits this long for the stream's next frame


class CameraFeed:
    def __init__(self, session: zenoh.Session, counters: BusCounters, idle_s: float = IDLE_S) -> None:
        self.session, self.counters, self.idle_s = session, counters, idle_s
        self._lock = threading.Lock()
        self._arrived = threading.Condition(self._lock)
        self._subscribers: dict[str, object] = {}
        self._asked_s: dict[str, float] = {}
        self._latest: dict[str, tuple[float, bytes]] = {}  # robot -> (monotonic arrival, payload)

    def latest(self, robot_id: str) -> tuple[RGBDFrame, float] | None:
        """The robot's newest frame and its age in seconds (None: nothing arrived, or it did not
        decode), watching its stream from now on if nobody was."""
        now = time.monotonic()
        with self._lock:
            self._asked_s[robot_id] = now
            if robot_id not in self._subscribers:
                self._subscribers[robot_id] = self.session.declare_subscriber(
                    keys.rgbd(robot_id), lambda sample, robot=robot_id: self._on_frame(robot, sample)
                )
                self._arrived.wait_for(lambda: robot_id in self._latest, timeout=FIRST_FRAME_WAIT_S)
            idle = self._forget_idle(now)
            arrived = self._latest.get(robot_id)
        for subscriber in idle:  # outside the lock: a callback in flight may be waiting for it
            subscriber.undeclare()
        if arrived is None:
            return None
        frame = decode_or_drop(arrived[1], RGBDFrame, keys.rgbd(robot_id), self.counters)
        if frame is None:  # dropped once, not at every request
            with self._lock:
                if self._latest.get(robot_id) is arrived:
                    del self._latest[robot_id]
            return None
        return frame, time.monotonic() - arrived[0]

    def close(self) -> None:
        with self._lock:
            subscribers, self._subscribers = list(self._subscribers.values()), {}
        for subscriber in subscribers:
            subscriber.undeclare()

    def _on_frame(self, robot_id: str, sample: zenoh.Sample) -> None:
        with self._lock:
            self._latest[robot_id] = (time.monotonic(), sample.payload.to_bytes())
            self._arrived.notify_all()

    def _forget_idle(self, now: float) -> list:
        """Forgets the robots nobody asked for in idle_s (the lock held); their subscribers, to undeclare."""
        idle = [r for r, asked in self._asked_s.items() if now - asked > self.idle_s]
        for robot in idle:
            self._latest.pop(robot, None)
            del self._asked_s[robot]
        return [self._subscribers.pop(robot) for robot in idle]
