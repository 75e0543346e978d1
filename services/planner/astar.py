"""3D A* on a voxel grid, 26-connected, Euclidean step costs and the 26-connected "octile"
distance as heuristic (admissible and consistent: it is the exact path cost without obstacles).

Hart, Nilsson, Raphael, "A Formal Basis for the Heuristic Determination of Minimum Cost Paths",
1968. The search is compiled with numba (a binary heap over flat cell indices, lazy deletion,
ties broken towards the deeper node); compiled code is cached on disk, so only the first process
on a machine pays the compilation (about 2 s; the planner's `planning.warm_up()` plans once at start-up).

The search may be confined to a corridor, a mask on a grid `corridor_factor` times coarser
(planning.py's hierarchy), and it reads the clock every few thousand expansions, inside the
compiled loop, so a budget ends it within milliseconds of its deadline.
"""

import threading
import time

import numba
import numpy as np

SQRT2, SQRT3 = float(np.sqrt(2.0)), float(np.sqrt(3.0))
_CLOCK_EVERY_EXPANSIONS = 4096  # about 1 ms of search between two looks at the clock
_TIMED_OUT = -2
_NO_CORRIDOR = np.ones((1, 1, 1), np.bool_)
_NO_LANDMARKS = np.zeros((0, 1), np.float32)


class SearchTimeout(Exception):
    """A* ran past its time budget."""


@numba.njit(cache=True, inline="always")
def _octile(x, y, z, gx, gy, gz):
    a, b, c = abs(x - gx), abs(y - gy), abs(z - gz)
    if a < b:
        a, b = b, a
    if b < c:
        b, c = c, b
    if a < b:
        a, b = b, a
    return SQRT3 * c + SQRT2 * (b - c) + (a - b)


@numba.njit(cache=True, inline="always")
def _before(f, g, i, j):
    """Heap order: lower f first, then higher g (deeper nodes)."""
    return f[i] < f[j] or (f[i] == f[j] and g[i] > g[j])


@numba.njit(cache=True, inline="always")
def _swap(heap_f, heap_g, heap_i, a, b):
    heap_f[a], heap_f[b] = heap_f[b], heap_f[a]
    heap_g[a], heap_g[b] = heap_g[b], heap_g[a]
    heap_i[a], heap_i[b] = heap_i[b], heap_i[a]


@numba.njit(cache=True)
def _now_s():
    with numba.objmode(now="float64"):
        now = time.monotonic()
    return now


@numba.njit(cache=True, inline="always")
def _landmark_index(x, y, z, factor, ly, lz):
    return ((x // factor) * ly + y // factor) * lz + z // factor


@numba.njit(cache=True, inline="always")
def _heuristic(x, y, z, gx, gy, gz, landmarks, to_goal, factor, ly, lz):
    """The octile distance, or a landmark's bound where larger (landmarks.py): |d_L(cell) -
    d_L(goal)| on the grid `factor` times coarser the landmarks were made on, in its cells, so
    times factor less a coarse cell's diagonal either end (a path leaves and enters its coarse
    cells anywhere inside them)."""
    h = _octile(x, y, z, gx, gy, gz)
    index = _landmark_index(x, y, z, factor, ly, lz)
    for k in range(to_goal.size):
        here = landmarks[k, index]
        if np.isfinite(here) and np.isfinite(to_goal[k]):
            h = max(h, factor * (abs(here - to_goal[k]) - (2.0 * SQRT3 if factor > 1 else 0.0)))
    return h


@numba.njit(cache=True)
def _search(
    blocked, start, goal, weight, g_cost, parent, stamp, generation, corridor, corridor_factor, deadline_s, landmarks,
    landmark_factor, landmark_shape,
):  # fmt: skip
    """(path cells (K, 3) or empty, expansions); expansions == _TIMED_OUT when the clock passed
    deadline_s (time.monotonic seconds; inf for none). With corridor_factor > 0 only cells whose
    coarse cell (index // corridor_factor) is True in `corridor` are entered; with landmarks
    (K, cells) the heuristic takes their bounds too.

    g_cost, parent and stamp are per-cell work arrays kept between calls: a cell's entries are
    valid in this search only where stamp == generation (open), or -generation (closed)."""
    nx, ny, nz = blocked.shape
    flat_blocked = blocked.ravel()
    capacity = 1024
    heap_f = np.empty(capacity)
    heap_g = np.empty(capacity)
    heap_i = np.empty(capacity, np.int64)
    size = 0
    moves = np.empty((26, 3), np.int64)
    step = np.empty(26)
    k = 0
    for dx in range(-1, 2):
        for dy in range(-1, 2):
            for dz in range(-1, 2):
                if dx != 0 or dy != 0 or dz != 0:
                    moves[k, 0], moves[k, 1], moves[k, 2] = dx, dy, dz
                    step[k] = np.sqrt(dx * dx + dy * dy + dz * dz)
                    k += 1
    gx, gy, gz = goal[0], goal[1], goal[2]
    start_index = (start[0] * ny + start[1]) * nz + start[2]
    goal_index = (gx * ny + gy) * nz + gz
    ly, lz = landmark_shape[1], landmark_shape[2]
    to_goal = np.empty(landmarks.shape[0], np.float32)
    for k in range(landmarks.shape[0]):
        to_goal[k] = landmarks[k, _landmark_index(gx, gy, gz, landmark_factor, ly, lz)]
    g_cost[start_index] = 0.0
    parent[start_index] = -1
    stamp[start_index] = generation
    h_start = _heuristic(start[0], start[1], start[2], gx, gy, gz, landmarks, to_goal, landmark_factor, ly, lz)
    heap_f[0], heap_g[0], heap_i[0] = weight * h_start, 0.0, start_index
    size = 1
    expansions = 0
    found = False
    while size > 0:
        # pop the root
        index, g = heap_i[0], heap_g[0]
        size -= 1
        heap_f[0], heap_g[0], heap_i[0] = heap_f[size], heap_g[size], heap_i[size]
        hole = 0
        while True:
            left = 2 * hole + 1
            if left >= size:
                break
            child = left
            if left + 1 < size and _before(heap_f, heap_g, left + 1, left):
                child = left + 1
            if _before(heap_f, heap_g, child, hole):
                _swap(heap_f, heap_g, heap_i, child, hole)
                hole = child
            else:
                break
        if stamp[index] == -generation:
            continue
        if index == goal_index:
            found = True
            break
        stamp[index] = -generation
        expansions += 1
        if expansions % _CLOCK_EVERY_EXPANSIONS == 0 and _now_s() > deadline_s:
            return np.empty((0, 3), np.int64), _TIMED_OUT
        x, rest = divmod(index, ny * nz)
        y, z = divmod(rest, nz)
        for m in range(26):
            cx, cy, cz = x + moves[m, 0], y + moves[m, 1], z + moves[m, 2]
            if cx < 0 or cy < 0 or cz < 0 or cx >= nx or cy >= ny or cz >= nz:
                continue
            neighbour = (cx * ny + cy) * nz + cz
            if flat_blocked[neighbour] or stamp[neighbour] == -generation:
                continue
            f = corridor_factor
            if f > 0 and not corridor[cx // f, cy // f, cz // f]:
                continue
            g_new = g + step[m]
            if stamp[neighbour] == generation and g_new >= g_cost[neighbour]:
                continue
            stamp[neighbour] = generation
            g_cost[neighbour] = g_new
            parent[neighbour] = index
            if size == capacity:
                capacity *= 2
                heap_f = np.concatenate((heap_f, np.empty(capacity - size)))
                heap_g = np.concatenate((heap_g, np.empty(capacity - size)))
                heap_i = np.concatenate((heap_i, np.empty(capacity - size, np.int64)))
            hole = size
            heap_f[hole], heap_g[hole], heap_i[hole] = (
                g_new + weight * _heuristic(cx, cy, cz, gx, gy, gz, landmarks, to_goal, landmark_factor, ly, lz),
                g_new,
                neighbour,
            )
            size += 1
            while hole > 0:
                up = (hole - 1) // 2
                if _before(heap_f, heap_g, hole, up):
                    _swap(heap_f, heap_g, heap_i, up, hole)
                    hole = up
                else:
                    break
    if not found:
        return np.empty((0, 3), np.int64), expansions
    length = 1
    index = goal_index
    while parent[index] != -1:
        index = parent[index]
        length += 1
    path = np.empty((length, 3), np.int64)
    index = goal_index
    for k in range(length - 1, -1, -1):
        x, rest = divmod(index, ny * nz)
        path[k, 0], path[k, 1], path[k, 2] = x, rest // nz, rest % nz
        index = parent[index]
    return path, expansions


class _Workspace:
    """Per-cell work arrays reused across searches on grids of up to `capacity` cells (one search
    at a time). Their pages are faulted in on first use, a fifth of a second for a floor's 18 M
    cells: reserve() does that before a query has to (the first plan on a new grid size
    took 0.4 s more)."""

    def __init__(self, capacity: int) -> None:
        self.lock = threading.Lock()
        self.g_cost = np.empty(capacity)
        self.parent = np.empty(capacity, np.int64)
        self.stamp = np.zeros(capacity, np.int32)
        self.generation = 0
        self.faulted = 0  # the leading cells whose pages reserve() has touched

    def arrays(self):
        if self.generation >= 2**31 - 2:
            self.stamp[:] = 0
            self.generation = 0
        self.generation += 1
        return self.g_cost, self.parent, self.stamp, self.generation


_WORKSPACES: dict[int, _Workspace] = {}  # by capacity (a power of two), least recently used first
_MAX_WORKSPACES = 8


def _workspace(size: int) -> _Workspace:
    """The workspace for grids of `size` cells: one of a power-of-two capacity, so that a map
    that grows a little, or the escape's small local grids, do not each allocate their own, and
    the one every query uses is the last to be dropped."""
    capacity = 1 << max(12, (size - 1).bit_length())
    workspace = _WORKSPACES.pop(capacity, None) or _Workspace(capacity)
    _WORKSPACES[capacity] = workspace
    while len(_WORKSPACES) > _MAX_WORKSPACES:
        _WORKSPACES.pop(next(iter(_WORKSPACES)))
    return workspace


def reserve(size: int) -> None:
    """Faults in the work arrays for searches on a grid of `size` cells (while the planner is idle)."""
    workspace = _workspace(size)
    with workspace.lock:
        if workspace.faulted < size:
            done = slice(workspace.faulted, size)
            workspace.g_cost[done] = 0.0
            workspace.parent[done] = 0
            workspace.stamp[done] = 0  # 0 is "not seen" in every generation: no search is running (the lock)
            workspace.faulted = size


def astar(
    blocked: np.ndarray,
    start: tuple[int, int, int],
    goal: tuple[int, int, int],
    *,
    deadline_s: float | None = None,
    heuristic_weight: float = 1.0,
    corridor: np.ndarray | None = None,
    corridor_factor: int = 0,
    landmarks: np.ndarray | None = None,
    landmark_factor: int = 1,
) -> np.ndarray | None:
    """The cells (K, 3) of a shortest 26-connected path from start to goal avoiding blocked cells,
    or None when there is none. Raises SearchTimeout when time.monotonic() passes deadline_s.

    heuristic_weight > 1 is weighted A* (Pohl 1970): the path costs at most that factor more than
    the shortest, for far fewer expansions in open 3D space. With a corridor (a bool grid
    corridor_factor times coarser than blocked), the path keeps to the cells inside it. landmarks
    (K, cells) float32, path lengths in cells from K landmarks on this grid or on the one
    landmark_factor times coarser (landmarks.py), tighten the heuristic: far fewer expansions
    where walls make paths long (from a coarse grid a bound, not exact: weighted A* then)."""
    blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
    if blocked.ndim != 3:
        raise ValueError(f"blocked must be a 3D grid, got shape {blocked.shape}")
    for name, cell in (("start", start), ("goal", goal)):
        if len(cell) != 3 or not all(0 <= c < n for c, n in zip(cell, blocked.shape)):
            raise ValueError(f"{name} {tuple(cell)} lies outside the grid {blocked.shape}")
    if heuristic_weight < 1.0:
        raise ValueError(f"heuristic_weight must be >= 1 (admissible at 1), got {heuristic_weight}")
    if corridor is None:
        corridor, corridor_factor = _NO_CORRIDOR, 0
    elif corridor_factor < 1 or any(-(-n // corridor_factor) > m for n, m in zip(blocked.shape, corridor.shape)):
        raise ValueError(f"a corridor {corridor.shape} does not cover the grid {blocked.shape} at {corridor_factor}x")
    landmark_shape = -(-np.asarray(blocked.shape, np.int64) // max(landmark_factor, 1))
    if landmarks is None:
        landmarks, landmark_factor = _NO_LANDMARKS, 1
    elif landmarks.ndim != 2 or landmarks.shape[1] != landmark_shape.prod() or landmarks.dtype != np.float32:
        raise ValueError(
            f"landmarks must be (K, {landmark_shape.prod()}) float32 for a grid {landmark_factor}x coarser than "
            f"{blocked.shape}, got {landmarks.shape} {landmarks.dtype}"
        )
    if blocked[tuple(start)] or blocked[tuple(goal)]:
        return None
    workspace = _workspace(blocked.size)
    with workspace.lock:
        path, expansions = _search(
            blocked,
            np.asarray(start, np.int64),
            np.asarray(goal, np.int64),
            float(heuristic_weight),
            *workspace.arrays(),
            np.ascontiguousarray(corridor, dtype=np.bool_),
            int(corridor_factor),
            np.inf if deadline_s is None else float(deadline_s),
            landmarks,
            int(landmark_factor),
            landmark_shape,
        )
    if expansions == _TIMED_OUT:
        raise SearchTimeout("A* ran out of time before reaching the goal")
    return path if len(path) else None
