"""3D A* on a voxel grid, 26-connected, Euclidean costs and heuristic (admissible, consistent).

Hart, Nilsson, Raphael, "A Formal Basis for the Heuristic Determination of Minimum Cost Paths",
1968. Cells are flattened into a padded array so neighbour tests need no bounds checks.
"""

import heapq
import itertools
import math
import time

import numpy as np


class SearchTimeout(Exception):
    """A* ran past its time budget."""


def astar(
    blocked: np.ndarray, start: tuple[int, int, int], goal: tuple[int, int, int], *, deadline_s: float | None = None
) -> list[tuple[int, int, int]] | None:
    """The cells of a shortest 26-connected path from start to goal avoiding blocked cells,
    or None when there is none. Raises SearchTimeout past time.monotonic() > deadline_s."""
    for name, cell in (("start", start), ("goal", goal)):
        if not all(0 <= c < n for c, n in zip(cell, blocked.shape)):
            raise ValueError(f"{name} {cell} lies outside the grid {blocked.shape}")
    if blocked[start] or blocked[goal]:
        return None
    padded = np.pad(blocked, 1, constant_values=True)
    free = ~padded.reshape(-1)
    sy, sz = padded.shape[1] * padded.shape[2], padded.shape[2]

    def flat(cell):
        return (cell[0] + 1) * sy + (cell[1] + 1) * sz + (cell[2] + 1)

    def unflat(index):
        return index // sy - 1, (index % sy) // sz - 1, index % sz - 1

    moves = [
        (dx * sy + dy * sz + dz, math.sqrt(dx * dx + dy * dy + dz * dz))
        for dx, dy, dz in itertools.product((-1, 0, 1), repeat=3)
        if (dx, dy, dz) != (0, 0, 0)
    ]
    gx, gy, gz = goal
    start_index, goal_index = flat(start), flat(goal)

    def heuristic(index):
        x, y, z = index // sy, (index % sy) // sz, index % sz
        return math.sqrt((x - gx - 1) ** 2 + (y - gy - 1) ** 2 + (z - gz - 1) ** 2)

    cost = {start_index: 0.0}
    parent = {start_index: -1}
    frontier = [(heuristic(start_index), -0.0, start_index)]  # ties: deepest first
    closed = set()
    expansions = 0
    while frontier:
        _, negative_g, index = heapq.heappop(frontier)
        g = -negative_g
        if index in closed:
            continue
        if index == goal_index:
            path = []
            while index != -1:
                path.append(unflat(index))
                index = parent[index]
            return path[::-1]
        closed.add(index)
        expansions += 1
        if deadline_s is not None and expansions % 512 == 0 and time.monotonic() > deadline_s:
            raise SearchTimeout(f"A* expanded {expansions} cells without reaching the goal")
        for offset, step in moves:
            neighbour = index + offset
            if not free[neighbour] or neighbour in closed:
                continue
            g_new = g + step
            if g_new < cost.get(neighbour, math.inf):
                cost[neighbour] = g_new
                parent[neighbour] = index
                heapq.heappush(frontier, (g_new + heuristic(neighbour), -g_new, neighbour))
    return None
