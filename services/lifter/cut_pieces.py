"""Pieces of one object that the frame's border cut. A camera close to a long object sees a part
of it at a time, its mask cut by the image's border: hall's 2 m couch, flown over at 1.4 m, was
seen as its two ends, two clusters 0.2 m apart whose boxes do not overlap (merge_overlapping does
not join them), and became two couches. Two clusters of a label are one object when both hold
observations the frame cut, no frame shows both (two objects side by side are seen together),
and the boxes of their observations come within `gap_m` of each other."""

import numpy as np

from services.lifter.lifting import Observation


def join_cut_pieces(groups: list[list[Observation]], gap_m: float) -> list[list[Observation]]:
    """The groups with such pieces joined, pair by pair (first pair in index order first)."""
    groups = [list(g) for g in groups]
    while (pair := _first_pair(groups, gap_m)) is not None:
        i, j = pair
        groups[i] += groups.pop(j)
    return groups


def _first_pair(groups: list[list[Observation]], gap_m: float) -> tuple[int, int] | None:
    cut = [i for i, g in enumerate(groups) if any(o.cut_by_frame for o in g)]
    if len(cut) < 2:
        return None
    frames = {i: {o.stamp_ns for o in groups[i]} for i in cut}
    low = {i: np.min([o.aabb_min_world_m for o in groups[i]], axis=0) for i in cut}
    high = {i: np.max([o.aabb_max_world_m for o in groups[i]], axis=0) for i in cut}
    for n, i in enumerate(cut):
        for j in cut[n + 1 :]:
            apart = np.maximum(low[j] - high[i], low[i] - high[j])  # per axis; <= 0 where they overlap
            if np.all(apart <= gap_m) and not frames[i] & frames[j]:
                return i, j
    return None
