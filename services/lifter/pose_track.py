"""The pose each frame was lifted at (its fused depth's world_from_camera), so that a SLAM
system's corrections (liftnav.PoseCorrections, by frame id or stamp) say how the lifter's
observations move (liftnav.pose_corrections)."""

import bisect
import collections

import numpy as np

from liftnav.messages import PoseCorrection
from liftnav.pose_corrections import CorrectionDeltas
from liftnav.stamps import nearest_stamp


class PoseTrack:
    def __init__(self, max_frames: int = 200_000, stamp_tolerance_ns: int = 1_000_000) -> None:
        self._by_frame: collections.OrderedDict[int, tuple[int, np.ndarray]] = collections.OrderedDict()
        self._by_stamp: dict[int, np.ndarray] = {}
        self._stamps: list[int] = []  # sorted: frames come in stamp order, nearly always
        self.max_frames, self.stamp_tolerance_ns = max_frames, stamp_tolerance_ns

    def __len__(self) -> int:
        return len(self._by_frame)

    def add(self, frame_id: int, stamp_ns: int, world_from_camera) -> None:
        pose = np.asarray(world_from_camera, float)
        self._by_frame[frame_id] = (stamp_ns, pose)
        if stamp_ns not in self._by_stamp:
            bisect.insort(self._stamps, stamp_ns)
        self._by_stamp[stamp_ns] = pose
        while len(self._by_frame) > self.max_frames:
            _, (old_stamp, _) = self._by_frame.popitem(last=False)
            if self._by_stamp.pop(old_stamp, None) is not None:
                del self._stamps[bisect.bisect_left(self._stamps, old_stamp)]

    def _lifted_at(self, correction: PoseCorrection) -> tuple[int, np.ndarray] | None:
        if correction.frame_id is not None and correction.frame_id in self._by_frame:
            return self._by_frame[correction.frame_id]
        k = nearest_stamp(self._stamps, correction.stamp_ns, self.stamp_tolerance_ns)
        return None if k is None else (self._stamps[k], self._by_stamp[self._stamps[k]])

    def deltas(self, corrections: list[PoseCorrection]) -> CorrectionDeltas:
        """How the frames move, from the corrections that name a frame lifted here (the rest are
        frames this lifter never saw)."""
        stamps, old, new = [], [], []
        for correction in corrections:
            lifted = self._lifted_at(correction)
            if lifted is not None:
                stamps.append(lifted[0])
                old.append(lifted[1])
                new.append(correction.world_from_camera)
        return CorrectionDeltas(stamps, old, new)
