"""Pieces of one object that the frame's border cut. A camera close to a long object sees a part
of it at a time, its mask cut by the image's border: hall's 2 m couch, flown over at 1.4 m, was
seen as its two ends, two clusters 0.2 m apart whose boxes do not overlap (merge_overlapping does
not join them), and became two couches. Two clusters of a label are one object when both hold
observations the frame cut, no frame shows both (two objects side by side are seen together),
and the boxes of their observations come within `gap_m` of each other."""

from dataclasses import dataclass

import numpy as np

from services.lifter.lifting import Observation


def join_cut_pieces(groups: list[list[Observation]], gap_m: float) -> list[list[Observation]]:
    """The groups with such pieces joined, pair by pair (first pair in index order first)."""
    groups = [list(g) for g in groups]
    pieces = [_Piece.of(g) for g in groups]
    while (pair := _first_pair(pieces, gap_m)) is not None:
        i, j = pair
        groups[i] += groups.pop(j)
        pieces.pop(j)
        pieces[i] = _Piece.of(groups[i])
    return groups


@dataclass(frozen=True)
class _Piece:
    cut: bool  # holds an observation the frame cut
    frames: frozenset[int]
    low_m: np.ndarray  # (3,) the hull of its observations' boxes
    high_m: np.ndarray

    @classmethod
    def of(cls, members: list[Observation]) -> "_Piece":
        cut = any(o.cut_by_frame for o in members)
        if not cut:
            return cls(False, frozenset(), np.zeros(3), np.zeros(3))
        low = np.min([o.aabb_min_world_m for o in members], axis=0)
        high = np.max([o.aabb_max_world_m for o in members], axis=0)
        return cls(True, frozenset(o.stamp_ns for o in members), low, high)


def _first_pair(pieces: list[_Piece], gap_m: float) -> tuple[int, int] | None:
    cut = np.flatnonzero([p.cut for p in pieces])
    if len(cut) < 2:
        return None
    low, high = np.array([pieces[i].low_m for i in cut]), np.array([pieces[i].high_m for i in cut])
    apart = np.maximum(low[None] - high[:, None], low[:, None] - high[None])  # per axis; <= 0 where they overlap
    near = np.triu(np.all(apart <= gap_m, axis=2), k=1)
    for a, b in np.argwhere(near):  # row-major: index order
        i, j = int(cut[a]), int(cut[b])
        if not pieces[i].frames & pieces[j].frames:
            return i, j
    return None
