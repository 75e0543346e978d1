"""How frames move when a SLAM system corrects past poses (liftnav.PoseCorrections): each
corrected frame's pose changes by a world-frame delta (new @ old^-1); the frames between two
corrected ones move rigidly with the one before them, as a SLAM system's frames move with their
keyframe; frames before the first correction and after the last stay (those after a loop
closure come with the corrected estimate). The mapper's keyframes and the lifter's observations
move by the same rule."""

import bisect

import numpy as np


class CorrectionDeltas:
    def __init__(self, stamps_ns, old_world_from_camera, new_world_from_camera) -> None:
        """The corrected frames' stamps and their poses before and after (any order)."""
        order = np.argsort(np.asarray(stamps_ns, np.int64), kind="stable")
        self.stamps_ns = [int(stamps_ns[i]) for i in order]
        self.deltas = [np.asarray(new_world_from_camera[i], float) @ np.linalg.inv(np.asarray(
            old_world_from_camera[i], float)) for i in order]  # fmt: skip

    def __len__(self) -> int:
        return len(self.stamps_ns)

    def at(self, stamp_ns: int) -> np.ndarray | None:
        """(4, 4) how a frame of this stamp moves, or None when it stays."""
        if not self.stamps_ns or stamp_ns < self.stamps_ns[0] or stamp_ns > self.stamps_ns[-1]:
            return None
        return self.deltas[bisect.bisect_right(self.stamps_ns, stamp_ns) - 1]


def moved_points(delta: np.ndarray, points_m: np.ndarray) -> np.ndarray:
    """(N, 3) points moved by a (4, 4) delta."""
    return np.asarray(points_m, float) @ delta[:3, :3].T + delta[:3, 3]


def moved_box(delta: np.ndarray, low_m: np.ndarray, high_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The axis-aligned box around a box's 8 corners moved by delta."""
    corners = np.array([[x, y, z] for x in (low_m[0], high_m[0]) for y in (low_m[1], high_m[1])
                        for z in (low_m[2], high_m[2])])  # fmt: skip
    moved = moved_points(delta, corners)
    return moved.min(axis=0), moved.max(axis=0)
