"""Detection within a rate budget (DETECTOR_MAX_RATE_HZ): each robot's newest frame at most
max_rate_hz times a second; the frames that arrive in between are skipped and counted, so a slow
model answers the present instead of falling behind. The rate achieved is measured either way."""

import collections
import time
from collections.abc import Callable

from liftnav.messages import RGBDFrame

RATE_WINDOW_S = 10.0


class RatePacer:
    def __init__(self, max_rate_hz: float | None, clock: Callable[[], float] = time.monotonic) -> None:
        self.max_rate_hz = max_rate_hz
        self._clock = clock
        self._newest: dict[str, RGBDFrame] = {}
        self._next_s: dict[str, float] = {}
        self._done_s: dict[str, collections.deque[float]] = collections.defaultdict(collections.deque)
        self.skipped = 0

    @property
    def holding(self) -> bool:
        """Whether a frame waits for its robot's next slot."""
        return bool(self._newest)

    def offer(self, frame: RGBDFrame) -> None:
        """Holds the robot's newest frame; the one it replaces is skipped."""
        if frame.robot_id in self._newest:
            self.skipped += 1
        self._newest[frame.robot_id] = frame

    def due(self) -> list[RGBDFrame]:
        """The held frames whose robot may be detected on now (every one without a budget)."""
        now = self._clock()
        ready = [r for r in self._newest if self.max_rate_hz is None or now >= self._next_s.get(r, now)]
        frames = [self._newest.pop(robot) for robot in ready]
        for frame in frames:
            if self.max_rate_hz is not None:
                self._next_s[frame.robot_id] = max(self._next_s.get(frame.robot_id, now) + 1.0 / self.max_rate_hz, now)
            self._done_s[frame.robot_id].append(now)
        return frames

    def rate_hz(self) -> dict[str, float]:
        """Detections a second over the last RATE_WINDOW_S, per robot."""
        now = self._clock()
        rates = {}
        for robot, done in self._done_s.items():
            while done and done[0] < now - RATE_WINDOW_S:
                done.popleft()
            rates[robot] = round(len(done) / RATE_WINDOW_S, 2)
        return rates
