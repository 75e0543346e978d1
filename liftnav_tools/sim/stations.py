"""Camera stations that see all of a world's free space, found on its mesh.

The free space is surveyed on a grid of SURVEY_CELL_M cells at SURVEY_HEIGHTS_M above the floor
(knee, waist and camera height): a cell is free when a ray cast down from above it meets the
floor or furniture (it is indoors) and no surface is within FREE_CLEARANCE_M. A station can
stand where the camera's orbit, at camera height, keeps STATION_MARGIN_M off every surface; it
sees a free cell when the straight line from the camera to it meets no surface and is at most
VIEW_RANGE_M long, so a cell hidden behind a couch counts as unseen. Stations are chosen greedily, the one that
sees most of what is still unseen first, until COVERAGE_TARGET of the free cells is seen or the
next station would add less than MIN_GAIN of them: one station per room or corridor, more for
an L-shaped one. The cells each station was the first to see are its region, so a report can
say how much of every region (room) the map observed.
"""

from dataclasses import dataclass

import numpy as np
import open3d as o3d
import open3d.core as o3c

SURVEY_CELL_M = 0.2
CANDIDATE_EVERY_N_CELLS = 2  # stations are tried every 0.4 m
FREE_CLEARANCE_M = 0.15
STATION_MARGIN_M = 0.3
MIN_ORBIT_RADIUS_M, MAX_ORBIT_RADIUS_M = 0.2, 0.6
VIEW_RANGE_M = 5.0  # under the mapper's depth_max_m (6 m)
COVERAGE_TARGET = 0.98
MIN_GAIN = 0.01
MAX_STATIONS = 24
CAMERA_ABOVE_FLOOR_M = 1.4
SURVEY_HEIGHTS_M = (0.4, 0.9)  # above the floor, besides the camera's own height


@dataclass
class Survey:
    stations: list[tuple[float, float, float]]  # (x, y, orbit radius), m
    cells_world_m: np.ndarray  # (N, 3) free cells, world frame
    region: np.ndarray  # (N,) index of the station that sees the cell first, -1 if none does
    floor_z_m: float

    @property
    def coverage(self) -> float:
        """The share of free cells some station sees (the camera path's planned coverage)."""
        return float(np.mean(self.region >= 0)) if len(self.region) else 0.0


def mesh_scene(vertices: np.ndarray, triangles: np.ndarray) -> o3d.t.geometry.RaycastingScene:
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3c.Tensor(np.asarray(vertices, np.float32)), o3c.Tensor(np.asarray(triangles, np.uint32)))
    return scene


def _scene(world) -> o3d.t.geometry.RaycastingScene:
    vertices, triangles, _ = world.mesh_arrays()
    return mesh_scene(vertices, triangles)


def _cast(scene, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
    rays = np.hstack([origins, directions]).astype(np.float32)
    return scene.cast_rays(o3c.Tensor(rays))["t_hit"].numpy()


def floor_height_m(scene, lo: np.ndarray, hi: np.ndarray) -> float:
    """The z most rays cast down from mid-height meet: the floor (furniture tops are smaller).
    Rays that meet nothing (outside the building) do not count."""
    xy = _grid_xy(lo, hi)
    mid_z = (lo[2] + hi[2]) / 2
    origins = np.column_stack([xy, np.full(len(xy), mid_z)])
    t = _cast(scene, origins, np.tile([0.0, 0.0, -1.0], (len(xy), 1)))
    hit_z = mid_z - t[np.isfinite(t)]
    if not len(hit_z):
        raise ValueError(f"no ray cast down from z={mid_z:.2f} m meets the mesh: is z its up axis?")
    bins = np.round(hit_z / 0.05).astype(int)
    values, counts = np.unique(bins, return_counts=True)
    return float(values[counts.argmax()] * 0.05)


def _grid_xy(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    xs = np.arange(lo[0] + SURVEY_CELL_M / 2, hi[0], SURVEY_CELL_M)
    ys = np.arange(lo[1] + SURVEY_CELL_M / 2, hi[1], SURVEY_CELL_M)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    return np.column_stack([gx.ravel(), gy.ravel()])


def _free_cells(world, scene, camera_z_m: float, floor_z_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(free cell centres (N, 3), their distance to the nearest surface (N,)); the cells at
    camera height come first."""
    lo, hi = world.bounds_m()
    xy = _grid_xy(lo, hi)
    top = np.column_stack([xy, np.full(len(xy), camera_z_m)]).astype(np.float32)
    down = _cast(scene, top, np.tile([0.0, 0.0, -1.0], (len(top), 1)))
    indoors = np.isfinite(down) & (camera_z_m - down >= floor_z_m - 0.1)
    heights = [camera_z_m] + [floor_z_m + h for h in SURVEY_HEIGHTS_M if floor_z_m + h < camera_z_m]
    points = np.vstack([np.column_stack([xy[indoors], np.full(int(indoors.sum()), z)]) for z in heights])
    points = points.astype(np.float32)
    clearance = scene.compute_distance(o3c.Tensor(points)).numpy() if len(points) else np.zeros(0, np.float32)
    free = clearance >= FREE_CLEARANCE_M
    return points[free].astype(float), clearance[free].astype(float)


def _visibility(scene, candidates: np.ndarray, cells: np.ndarray) -> np.ndarray:
    """(C, N) bool: which cells each candidate sees (unobstructed, within range)."""
    seen = np.zeros((len(candidates), len(cells)), bool)
    for i, origin in enumerate(candidates):
        offset = cells - origin
        length = np.linalg.norm(offset, axis=1)
        near = np.flatnonzero((length <= VIEW_RANGE_M) & (length > 1e-6))
        if not len(near):
            continue
        t = _cast(scene, np.tile(origin, (len(near), 1)), offset[near] / length[near, None])
        seen[i, near] = t >= length[near] - SURVEY_CELL_M / 2
    seen[np.arange(len(candidates)), _nearest(candidates, cells)] = True
    return seen


def _nearest(points: np.ndarray, cells: np.ndarray) -> np.ndarray:
    return np.array([int(np.argmin(np.linalg.norm(cells - p, axis=1))) for p in points], int)


def survey(world, stations=None) -> Survey:
    """The free cells at camera height and which of the stations (the world's own when None)
    sees each first."""
    scene = _scene(world)
    floor = floor_height_m(scene, *world.bounds_m())
    cells, _ = _free_cells(world, scene, world.camera_height_m, floor)
    stations = list(world.camera_stations if stations is None else stations)
    return Survey(stations, cells, _regions(scene, stations, cells, world.camera_height_m), floor)


def _regions(scene, stations, cells: np.ndarray, camera_z_m: float) -> np.ndarray:
    region = np.full(len(cells), -1, int)
    if not len(stations) or not len(cells):
        return region
    centres = np.array([[x, y, camera_z_m] for x, y, _ in stations])
    seen = _visibility(scene, centres, cells)
    for i in range(len(stations)):
        region[(region < 0) & seen[i]] = i
    return region


def place_stations(world) -> Survey:
    """Stations for a world that has none (see the module's docstring)."""
    scene = _scene(world)
    floor = floor_height_m(scene, *world.bounds_m())
    camera_z = world.camera_height_m
    cells, clearance = _free_cells(world, scene, camera_z, floor)
    if not len(cells):
        raise ValueError(
            f"world {world.name!r} has no free space at the camera's height ({camera_z:.2f} m, floor at "
            f"{floor:.2f} m): is the mesh closed around the floor, and is z its up axis?"
        )
    grid_index = np.round((cells[:, :2] - cells[:, :2].min(axis=0)) / SURVEY_CELL_M).astype(int)
    candidate = (
        np.all(grid_index % CANDIDATE_EVERY_N_CELLS == 0, axis=1)
        & (np.abs(cells[:, 2] - camera_z) < 1e-6)
        & (clearance >= MIN_ORBIT_RADIUS_M + STATION_MARGIN_M)
    )
    if not candidate.any():
        raise ValueError(f"world {world.name!r}: no place keeps a camera orbit {STATION_MARGIN_M} m off every surface")
    candidates, radii = cells[candidate], np.clip(clearance[candidate] - STATION_MARGIN_M, None, MAX_ORBIT_RADIUS_M)
    seen = _visibility(scene, candidates, cells)
    covered = np.zeros(len(cells), bool)
    chosen: list[int] = []
    while covered.mean() < COVERAGE_TARGET and len(chosen) < MAX_STATIONS:
        gains = seen[:, ~covered].sum(axis=1)
        best = int(gains.argmax())
        if gains[best] < max(1, MIN_GAIN * len(cells)):
            break
        chosen.append(best)
        covered |= seen[best]
    stations = [
        (round(float(candidates[i, 0]), 3), round(float(candidates[i, 1]), 3), round(float(radii[i]), 3))
        for i in chosen
    ]
    return Survey(stations, cells, _regions(scene, stations, cells, camera_z), floor)
