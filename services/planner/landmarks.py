"""Landmark distances for A*'s heuristic (ALT: A*, landmarks and the triangle inequality;
Goldberg & Harrelson, "Computing the shortest path: A* search meets graph theory", SODA 2005).

For a landmark L with shortest-path distances d_L, |d_L(n) - d_L(goal)| never exceeds the
path from n to the goal (the triangle inequality), so the largest over a few landmarks is an
admissible, consistent heuristic, and far tighter than the straight-line one where walls make
paths long: a search then floods no room that leads away from the goal. The distances are
computed once per map version, on the coarse grid the corridor search starts on
(InflatedGrid.prepare: 36 ms a landmark on a 30 x 20 m floor's 4x grid, 154 x 104 x 18 cells),
so that a query only looks them up.

Landmarks are chosen far apart (farthest-point: each the free cell farthest by path from those
chosen so far), in the largest free region; a cell no landmark reaches gets no bound from it.
"""

import numpy as np
from scipy import ndimage

from services.planner.geodesic import geodesic_distance_m

LANDMARKS = 12  # on a 30 x 20 m floor 6 left coarse searches of up to 32 ms, 12 none over 1.1 ms (0.7 s to make)


def landmark_distances(blocked: np.ndarray, count: int = LANDMARKS) -> np.ndarray:
    """(count, blocked.size) float32: the path length in cells from each landmark to every cell
    (inf where none reaches; fewer rows when the region has fewer cells, none when no cell is free)."""
    labels, _ = ndimage.label(~blocked, structure=np.ones((3, 3, 3), bool))
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    if sizes.max() == 0:
        return np.zeros((0, blocked.size), np.float32)
    region = labels == sizes.argmax()
    seed = tuple(int(c) for c in np.argwhere(region)[0])
    nearest = geodesic_distance_m(blocked, seed, 1.0)  # from the landmarks so far (the seed first)
    fields = []
    for _ in range(min(count, int(sizes.max()))):
        farthest = np.unravel_index(int(np.argmax(np.where(np.isfinite(nearest), nearest, -1.0))), blocked.shape)
        field = geodesic_distance_m(blocked, tuple(int(c) for c in farthest), 1.0)
        fields.append(field.astype(np.float32).ravel())
        nearest = field if len(fields) == 1 else np.minimum(nearest, field)
    return np.stack(fields)
