"""Landmark distances for A*'s heuristic (ALT: A*, landmarks and the triangle inequality;
Goldberg & Harrelson, "Computing the shortest path: A* search meets graph theory", SODA 2005).

For a landmark L with shortest-path distances d_L, |d_L(n) - d_L(goal)| never exceeds the
path from n to the goal (the triangle inequality), so the largest over a few landmarks is an
admissible, consistent heuristic, and far tighter than the straight-line one where walls make
paths long: a search then floods no room that leads away from the goal. The distances are
made once per map version while the planner is idle, on the grid 4x coarser (InflatedGrid.prepare:
about 60 ms a landmark on a 30 x 20 m floor's, 154 x 104 x 18 cells), so that a query only looks
them up: the full-resolution search bounds a cell by its coarse cell's (astar.py, planning.py).

Landmarks are chosen far apart (farthest-point: each the free cell farthest by path from those
chosen so far), in the largest free region; a cell no landmark reaches gets no bound from it.
"""

import numpy as np
from scipy import ndimage

from services.planner.geodesic import geodesic_distance_m

LANDMARKS = 12  # on a 30 x 20 m floor 6 left coarse searches of up to 32 ms, 12 none over 1.1 ms (0.7 s to make)


class Landmarks:
    """The landmark distances on one grid, made one landmark at a time (add_one: ~60 ms on a
    30 x 20 m floor's 4x grid), so that the planner's idle work never holds a query back longer;
    whatever has been made is a valid heuristic already (the bound of any subset is admissible)."""

    def __init__(self, blocked: np.ndarray, count: int = LANDMARKS) -> None:
        self.blocked = blocked
        labels, _ = ndimage.label(~blocked, structure=np.ones((3, 3, 3), bool))
        sizes = np.bincount(labels.ravel())
        sizes[0] = 0
        self._table = np.empty((min(count, int(sizes.max())), blocked.size), np.float32)
        self._made = 0
        self._nearest = None  # path lengths to the nearest landmark so far (from a seed before the first)
        if len(self._table):
            seed = tuple(int(c) for c in np.argwhere(labels == sizes.argmax())[0])
            self._nearest = geodesic_distance_m(blocked, seed, 1.0)

    @property
    def complete(self) -> bool:
        return self._made == len(self._table)

    def add_one(self) -> None:
        """The next landmark: the free cell farthest by path from those made (farthest-point)."""
        if self.complete:
            return
        reached = np.where(np.isfinite(self._nearest), self._nearest, -1.0)
        farthest = np.unravel_index(int(np.argmax(reached)), self.blocked.shape)
        field = geodesic_distance_m(self.blocked, tuple(int(c) for c in farthest), 1.0)
        self._table[self._made] = field.ravel()
        self._nearest = field if self._made == 0 else np.minimum(self._nearest, field)
        self._made += 1

    @property
    def distances(self) -> np.ndarray | None:
        """(landmarks made, cells) float32 path lengths in cells (inf where none reaches), or None before the first."""
        return self._table[: self._made] if self._made else None
