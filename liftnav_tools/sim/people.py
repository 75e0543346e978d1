"""People who walk through a simulated world (`NAME+people=N`, e.g. `demo+people=2` or
`procedural:7+people=3`): each a labelled `person` body the renderer draws (a cylinder for the
body, a sphere for the head: 1.75 m tall, 0.22 m radius), walking a straight path across the
room's free floor at a person's pace, back and forth, standing still a while at each end. Their
paths are drawn from a seed and pass a camera station's orbit 0.6 to 2.5 m out, so the camera
sees them cross and none walks into it.

A person is at a place that depends only on the time (seconds since the world started), so a
rendered recording, a simulated robot and the ground truth of a benchmark agree on where each
one was at every frame.
"""

from dataclasses import dataclass

import numpy as np

from liftnav_tools.sim.world import Part, World, cylinder, sphere

PERSON_LABEL = "person"
PERSON_RADIUS_M = 0.22
PERSON_HEIGHT_M = 1.75
HEAD_RADIUS_M = 0.12
WALK_SPEED_M_S = 1.2
STAND_S = 2.0  # at each end of the path
MIN_PATH_M = 2.5
# a path passes a camera station's orbit (the camera looks outwards from it) this far out: seen, never walked into
ORBIT_GAP_M = (0.6, 2.5)
FLOOR_CELL_M = 0.1
PERSON_COLORS_RGB = ((70, 90, 160), (150, 60, 60), (60, 130, 80), (120, 100, 60))


@dataclass(frozen=True)
class Walker:
    id: int  # its instance id in the rendered images
    start_xy_m: tuple[float, float]
    end_xy_m: tuple[float, float]
    speed_m_s: float = WALK_SPEED_M_S
    stand_s: float = STAND_S
    phase_s: float = 0.0  # where in its walk it is at time 0
    radius_m: float = PERSON_RADIUS_M
    height_m: float = PERSON_HEIGHT_M

    @property
    def length_m(self) -> float:
        return float(np.hypot(*np.subtract(self.end_xy_m, self.start_xy_m)))

    def position_at(self, time_s: float) -> np.ndarray:
        """(x, y) on the floor at time_s: walking start -> end, standing, end -> start, standing."""
        walk_s = self.length_m / self.speed_m_s
        period_s = 2 * (walk_s + self.stand_s)
        t = (time_s + self.phase_s) % period_s
        start, end = np.asarray(self.start_xy_m), np.asarray(self.end_xy_m)
        if t < walk_s:
            return start + (end - start) * t / walk_s
        if t < walk_s + self.stand_s:
            return end
        if t < 2 * walk_s + self.stand_s:
            return end + (start - end) * (t - walk_s - self.stand_s) / walk_s
        return start

    def parts_at(self, time_s: float, floor_z_m: float) -> list[Part]:
        x, y = self.position_at(time_s)
        body_m = self.height_m - 2 * HEAD_RADIUS_M
        return [
            cylinder((x, y, floor_z_m), self.radius_m, body_m, resolution=12),
            sphere((x, y, floor_z_m + body_m + HEAD_RADIUS_M), HEAD_RADIUS_M, resolution=8),
        ]

    def color_rgb(self) -> tuple[int, int, int]:
        return PERSON_COLORS_RGB[self.id % len(PERSON_COLORS_RGB)]


def people_mesh(walkers: list[Walker], time_s: float, floor_z_m: float):
    """vertices (V, 3) float32, triangles (T, 3) uint32 and triangle instance ids (T,) of the
    people at time_s."""
    vertices, triangles, instance, offset = [], [], [], 0
    for walker in walkers:
        for part in walker.parts_at(time_s, floor_z_m):
            vertices.append(part.vertices)
            triangles.append(part.triangles + offset)
            instance.append(np.full(len(part.triangles), walker.id, np.uint16))
            offset += len(part.vertices)
    return (np.concatenate(vertices).astype(np.float32), np.concatenate(triangles).astype(np.uint32),
            np.concatenate(instance))  # fmt: skip


def walkable_floor(world: World, clearance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(free (nx, ny) bool at FLOOR_CELL_M, the grid's origin): the floor no object stands on up
    to a person's height, clearance_m kept from each (floor and ceiling slabs are not obstacles)."""
    lo, hi = world.bounds_m()
    shape = np.maximum(np.ceil((hi[:2] - lo[:2]) / FLOOR_CELL_M).astype(int), 1)
    free = np.ones(shape, bool)
    floor_z = lo[2]
    for obj in world.objects:
        if obj.label in ("floor", "ceiling"):
            continue
        a, b = obj.aabb()
        if a[2] > floor_z + PERSON_HEIGHT_M or b[2] < floor_z + 0.05:  # above a person, or flat on the floor
            continue
        i0, j0 = np.floor((a[:2] - clearance_m - lo[:2]) / FLOOR_CELL_M).astype(int)
        i1, j1 = np.ceil((b[:2] + clearance_m - lo[:2]) / FLOOR_CELL_M).astype(int)
        free[max(i0, 0) : max(i1, 0), max(j0, 0) : max(j1, 0)] = False
    margin = int(np.ceil(clearance_m / FLOOR_CELL_M))  # the world's own edge, walls or not
    free[:margin, :], free[-margin:, :], free[:, :margin], free[:, -margin:] = False, False, False, False
    return free, lo[:2]


def plan_walkers(world: World, count: int, seed: int, first_id: int) -> list[Walker]:
    """count people with straight paths across free floor, each passing near a camera station;
    ValueError with a sentence when the world has no such path."""
    rng = np.random.default_rng(seed)
    free, origin = walkable_floor(world, PERSON_RADIUS_M + 0.1)
    cells = np.argwhere(free)
    if len(cells) < 2:
        raise ValueError(f"the world {world.name} has no free floor for a person to walk on")
    stations = np.asarray(world.camera_stations, float).reshape(-1, 3)
    walkers = []
    for k in range(count):
        for _ in range(2000):
            a, b = (origin + (cells[rng.integers(len(cells))] + 0.5) * FLOOR_CELL_M for _ in range(2))
            if np.hypot(*(b - a)) >= MIN_PATH_M and _clear(free, origin, a, b) and _passes_near(a, b, stations):
                break
        else:
            raise ValueError(
                f"no straight path of {MIN_PATH_M} m or more across the free floor of {world.name}, in a camera's "
                f"view and out of its way, for person {k + 1} of {count}"
            )
        start, end = (tuple(float(v) for v in p.round(3)) for p in (a, b))
        walkers.append(Walker(first_id + k, start, end, phase_s=round(float(rng.uniform(0, 6)), 3)))
    return walkers


def _clear(free: np.ndarray, origin: np.ndarray, a: np.ndarray, b: np.ndarray) -> bool:
    steps = int(np.ceil(np.hypot(*(b - a)) / (FLOOR_CELL_M / 2))) + 1
    cells = np.floor((a + np.linspace(0, 1, steps)[:, None] * (b - a) - origin) / FLOOR_CELL_M).astype(int)
    inside = np.all((cells >= 0) & (cells < free.shape), axis=1)
    return bool(inside.all() and free[cells[:, 0], cells[:, 1]].all())


def _passes_near(a: np.ndarray, b: np.ndarray, stations: np.ndarray) -> bool:
    """The path keeps out of every station's orbit by ORBIT_GAP_M[0] and comes within ORBIT_GAP_M[1] of one."""
    if len(stations) == 0:
        return True
    ab, centres, orbits_m = b - a, stations[:, :2], stations[:, 2]
    t = np.clip(((centres - a) @ ab) / (ab @ ab), 0, 1)
    gaps_m = np.linalg.norm(a + t[:, None] * ab - centres, axis=1) - orbits_m - PERSON_RADIUS_M
    return bool(gaps_m.min() >= ORBIT_GAP_M[0] and np.any(gaps_m <= ORBIT_GAP_M[1]))
