"""The latest planning map of every robot, followed from the mapper's MapSlices publications,
with its full-map queryable for late joiners and for updates that cannot be applied (a missed
full map, a grid of another geometry). Used by the planner and the gateway."""

import threading

import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, decode_or_drop
from liftnav.map_grid import RobotMap, apply_slices
from liftnav.messages import MapSlices


class MapFollower:
    def __init__(self, session: zenoh.Session, counters: BusCounters, *, query_timeout_s: float = 2.0) -> None:
        self.session, self.counters, self.query_timeout_s = session, counters, query_timeout_s
        self._lock = threading.Lock()
        self._maps: dict[str, RobotMap] = {}
        self._stamps_ns: dict[str, int] = {}
        self._frames_through_ns: dict[str, int] = {}
        self._needs_full: set[str] = set()

    def on_slices(self, _key: str, message: MapSlices) -> None:
        """A subscriber's handler: applies the update, or marks the robot for a full fetch."""
        with self._lock:
            updated = apply_slices(self._maps.get(message.robot_id), message)
            if updated is None:
                self._needs_full.add(message.robot_id)
            else:
                self._maps[message.robot_id] = updated
                self._stamps_ns[message.robot_id] = message.stamp_ns
                self._frames_through_ns[message.robot_id] = message.frames_through_stamp_ns

    def fetch_full(self, robots: str) -> None:
        """Asks the mappers of `robots` (a robot id or '*') for their full maps."""
        for reply in self.session.get(keys.map_slices(robots), timeout=self.query_timeout_s):
            if reply.ok is None:
                continue
            key = str(reply.ok.key_expr)
            message = decode_or_drop(reply.ok.payload.to_bytes(), MapSlices, key, self.counters)
            if message is not None and message.full:
                with self._lock:
                    self._needs_full.discard(message.robot_id)
                self.on_slices(key, message)

    def fetch_pending(self) -> None:
        """Full maps for the robots whose last update could not be applied."""
        with self._lock:
            pending = list(self._needs_full)
        for robot_id in pending:
            self.fetch_full(robot_id)

    def get(self, robot_id: str) -> RobotMap | None:
        """The robot's map, fetched from its mapper when none (or a stale one) is held."""
        with self._lock:
            missing = robot_id not in self._maps or robot_id in self._needs_full
        if missing:
            self.fetch_full(robot_id)
        with self._lock:
            return self._maps.get(robot_id)

    def stamp_ns(self, robot_id: str) -> int | None:
        """The stamp of the last map update held for the robot."""
        with self._lock:
            return self._stamps_ns.get(robot_id)

    def frames_through_ns(self, robot_id: str) -> int | None:
        """The stamp of the newest frame the held map holds (fused, its body volume cleared)."""
        with self._lock:
            return self._frames_through_ns.get(robot_id)

    def robots(self) -> list[str]:
        with self._lock:
            return sorted(self._maps)

    def held(self, robot_id: str) -> RobotMap | None:
        """The map held now, without asking the mapper."""
        with self._lock:
            return self._maps.get(robot_id)
