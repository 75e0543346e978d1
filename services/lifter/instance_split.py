"""Neighbours of one class stay separate instances. DBSCAN (eps 0.3 m) chains the
observations of chairs 0.1 m apart into one cluster: `banquet`'s 16 chairs became 4 instances,
procedural:42's seven 6. The frames know better: two detections of one label in the same frame
whose points lie APART_M or more apart are two objects (a cannot-link). A cluster two frames of
which show k of its label at once is split in k by k-means seeded with such a frame's points, and
again while a part still holds such pairs; clusters two frames show apart are not merged for
their overlapping boxes (registry.merge_overlapping). Two frames, not one: one frame may hold a
confused label (hall's couch was split by one)."""

import collections

import numpy as np
from scipy.cluster.vq import kmeans2

from services.lifter.lifting import Observation

APART_M = 0.3  # one frame's two detections of a label this far apart are two objects
MAX_SPLITS = 16  # k-means rounds per cluster (each splits one part)
CANNOT_LINK_FRAMES = 2


def _apart(points: np.ndarray) -> np.ndarray:
    """Indices of a greedy subset of the points mutually APART_M or more apart."""
    far = np.linalg.norm(points[:, None] - points[None], axis=2) >= APART_M
    kept: list[int] = []
    for i in range(len(points)):
        if far[i, kept].all():
            kept.append(i)
    return np.array(kept, int)


def _seeds(members: list[Observation]) -> np.ndarray | None:
    """k points to seed k-means with: the most of the label CANNOT_LINK_FRAMES frames show at once,
    APART_M apart, from one of them; None when fewer frames than that show two (one frame may
    hold a confused label: a bench called a couch beside the couch)."""
    frames = collections.defaultdict(list)
    for o in members:
        frames[o.stamp_ns].append(o.point_world_m)
    shown = []
    for points in frames.values():
        if len(points) > 1:
            points = np.asarray(points)
            shown.append(points[_apart(points)])
    shown.sort(key=len, reverse=True)
    if len(shown) < CANNOT_LINK_FRAMES or len(shown[CANNOT_LINK_FRAMES - 1]) < 2:
        return None
    k = len(shown[CANNOT_LINK_FRAMES - 1])  # at least this many, in that many frames
    return shown[CANNOT_LINK_FRAMES - 1][:k]


def split_co_visible(members: list[Observation], *, min_members: int) -> list[list[Observation]]:
    """The cluster split so that no part holds two of one frame's detections APART_M apart; a
    piece of fewer than min_members observations (as DBSCAN's min_samples), or than a quarter of
    its share of the part, is noise (the part's outliers, which k-means gives a centre of their
    own: a phantom chair on banquet) and dropped."""
    parts, done = [list(members)], []
    for _ in range(MAX_SPLITS):
        if not parts:
            break
        part = parts.pop()
        seeds = _seeds(part)
        if seeds is None:
            done.append(part)
            continue
        points = np.array([o.point_world_m for o in part])
        _, labels = kmeans2(points, seeds, iter=20, minit="matrix", missing="raise", check_finite=False)
        pieces = [[o for o, k in zip(part, labels) if k == c] for c in range(len(seeds))]
        smallest = max(min_members, len(part) // (4 * len(seeds)))  # a quarter of a fair share: outliers
        pieces = [p for p in pieces if len(p) >= smallest]
        if len(pieces) < 2:  # k-means could not part them: leave it whole
            done.append(part)
            continue
        parts += pieces
    return done + parts


def cannot_link(a: list[Observation], b: list[Observation]) -> bool:
    """Two frames or more have a detection in each group APART_M or more apart: they are two objects
    (one frame may be one detection k-means put on the wrong side)."""
    by_frame = collections.defaultdict(list)
    for o in a:
        by_frame[o.stamp_ns].append(o.point_world_m)
    frames = set()
    for o in b:
        for point in by_frame.get(o.stamp_ns, ()):
            if np.linalg.norm(point - o.point_world_m) >= APART_M:
                frames.add(o.stamp_ns)
                if len(frames) >= CANNOT_LINK_FRAMES:
                    return True
    return False
