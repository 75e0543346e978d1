"""Pairs each frame's detections with its fused depth by frame id, with a bounded wait."""

from liftnav.messages import Detections, FusedDepth


class FrameJoiner:
    def __init__(self, max_pending: int = 32) -> None:
        self.max_pending = max_pending
        self._detections: dict[tuple[str, int], Detections] = {}
        self._depth: dict[tuple[str, int], FusedDepth] = {}
        self.stale = 0

    def _add(self, pending: dict, other: dict, key, item):
        if key in other:
            return other.pop(key)
        pending[key] = item
        while len(pending) > self.max_pending:  # oldest first (dicts keep insertion order)
            del pending[next(iter(pending))]
            self.stale += 1
        return None

    def add_detections(self, message: Detections) -> tuple[Detections, FusedDepth] | None:
        depth = self._add(self._detections, self._depth, (message.robot_id, message.frame_id), message)
        return None if depth is None else (message, depth)

    def add_depth(self, message: FusedDepth) -> tuple[Detections, FusedDepth] | None:
        detections = self._add(self._depth, self._detections, (message.robot_id, message.frame_id), message)
        return None if detections is None else (detections, message)
