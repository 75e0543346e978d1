"""Floor-scale procedural worlds (`procedural-floor:SEED`, or `procedural-floor:SEED:WxH` for a
floor of that size in metres): an office or apartment floor of 20-40 x 15-30 m (drawn from the
seed unless given), rooms off corridors, so that the mapper's and the planner's costs can be
taken where they grow.

A 2 m corridor runs along x through the middle of the floor; a floor 28 m or longer has a second
one across it, along y. The rest is rooms, 4-8 m wide, 6-16 of them, each with one 1 m doorway
(lintel at 2.1 m) onto the corridor it lies along. Each room is furnished as a procedural room
is (procedural.py: tv and clock on walls, sets, furniture against walls and free standing), with
4-9 objects, its doorway kept clear. Camera stations: one or two per room (procedural.py's rule)
and one every CORRIDOR_STATION_EVERY_M along each corridor; 90 frames each.
"""

import numpy as np

from liftnav_tools.sim.furniture import partition
from liftnav_tools.sim.procedural import _Layout, _Rect, _stations, _wall_objects, furnish
from liftnav_tools.sim.world import World, WorldObject, room_structure

CORRIDOR_M = 2.0
DOOR_M, LINTEL_M = 1.0, 2.1
WALL_M = 0.1
CORRIDOR_STATION_EVERY_M = 5.0
FRAMES_PER_STATION = 90
MIN_SIZE_M, MAX_SIZE_M = (20.0, 15.0), (40.0, 30.0)


def _shifted(obj: WorldObject, dx: float, dy: float) -> WorldObject:
    for part in obj.parts:
        part.vertices = part.vertices + np.array([dx, dy, 0.0])
    return obj


def _split(lo: float, hi: float, rng: np.random.Generator) -> list[float]:
    """Room boundaries along [lo, hi]: rooms 4-8 m wide."""
    count = max(1, int(round((hi - lo) / rng.uniform(4.5, 7.0))))
    while (hi - lo) / count > 8.0:
        count += 1
    while count > 1 and (hi - lo) / count < 4.0:
        count -= 1
    return list(np.linspace(lo, hi, count + 1))


def parse_floor_name(name: str) -> tuple[int, tuple[float, float] | None]:
    """`procedural-floor:SEED` or `procedural-floor:SEED:WxH` -> (seed, (W, H) or None); ValueError
    with the form when it is neither, or when W x H lies outside 20-40 x 15-30 m."""
    parts = name.split(":")[1:]
    form = "procedural-floor:SEED or procedural-floor:SEED:WxH (a non-negative integer seed, W x H in metres)"
    if not 1 <= len(parts) <= 2 or not parts[0].isdigit():
        raise ValueError(f"a procedural floor is named {form}, not {name!r}")
    if len(parts) == 1:
        return int(parts[0]), None
    try:
        width_m, height_m = (float(v) for v in parts[1].lower().split("x"))
    except ValueError:
        raise ValueError(f"a procedural floor is named {form}, not {name!r}") from None
    if not (MIN_SIZE_M[0] <= width_m <= MAX_SIZE_M[0] and MIN_SIZE_M[1] <= height_m <= MAX_SIZE_M[1]):
        raise ValueError(f"a procedural floor is 20-40 m by 15-30 m, not {width_m:g} x {height_m:g} ({name!r})")
    return int(parts[0]), (width_m, height_m)


class _Floor:
    def __init__(self, seed: int, size_m: tuple[float, float] | None) -> None:
        self.seed, self.given_size = seed, size_m
        self.rng = rng = np.random.default_rng([seed, 20261217])
        sx = float(np.round(rng.uniform(20.0, 40.0)))
        sy = float(np.round(rng.uniform(15.0, min(30.0, sx))))
        if size_m is not None:
            sx, sy = size_m
        self.size = (sx, sy, 2.8)
        self.objects: list[WorldObject] = room_structure(self.size)
        self.next_id = len(self.objects) + 1
        self.stations: list[tuple[float, float, float]] = []
        self.corridor_y = float(np.round(rng.uniform(0.4, 0.6) * (sy - CORRIDOR_M), 1))
        self.cross_x = float(np.round(rng.uniform(0.35, 0.65) * (sx - CORRIDOR_M), 1)) if sx >= 28.0 else None

    def wall(self, lo, hi) -> None:
        self.objects.append(partition(self.next_id, lo, hi))
        self.next_id += 1

    def x_wall_with_doors(self, y: float, x_lo: float, x_hi: float, doors: list[float]) -> None:
        """A wall along x at y over [x_lo, x_hi], with a doorway starting at each of `doors`."""
        h = self.size[2]
        edge = x_lo
        for door in sorted(doors):
            self.wall((edge, y, 0.0), (door, y + WALL_M, h))
            self.wall((door, y, LINTEL_M), (door + DOOR_M, y + WALL_M, h))
            edge = door + DOOR_M
        self.wall((edge, y, 0.0), (x_hi, y + WALL_M, h))

    def room(self, x0: float, x1: float, y0: float, y1: float, door_x: float, door_at_y0: bool) -> None:
        """Furniture and stations for the room [x0, x1] x [y0, y1], its doorway at door_x on the
        corridor side (y0 or y1)."""
        inner = (x0 + WALL_M, x1, y0, y1)
        size = (inner[1] - inner[0], inner[3] - inner[2], self.size[2])
        layout = _Layout(self.rng, size)
        layout.next_id = self.next_id
        local_door = door_x - inner[0]
        if door_at_y0:
            layout.rects.append(_Rect(local_door - 0.2, 0.0, local_door + DOOR_M + 0.2, 1.2, tall=True))
        else:
            layout.rects.append(_Rect(local_door - 0.2, size[1] - 1.2, local_door + DOOR_M + 0.2, size[1], tall=True))
        _wall_objects(layout)
        objects = furnish(layout, int(self.rng.integers(4, 10)))
        self.objects += [_shifted(o, inner[0], inner[2]) for o in objects]
        self.next_id = layout.next_id
        self.stations += [(x + inner[0], y + inner[2], r) for x, y, r in _stations(layout, [(0.0, size[0])])]

    def build(self) -> World:
        sx, sy, h = self.size
        cy, cx = self.corridor_y, self.cross_x
        segments = [(0.0, sx)] if cx is None else [(0.0, cx), (cx + CORRIDOR_M, sx)]
        doors_low, doors_high = [], []
        for lo, hi in segments:
            bounds = _split(lo, hi, self.rng)
            for a, b in zip(bounds[:-1], bounds[1:]):
                if a > lo:  # walls between rooms, on both sides of the corridor
                    self.wall((a, 0.0, 0.0), (a + WALL_M, cy, h))
                    self.wall((a, cy + CORRIDOR_M + WALL_M, 0.0), (a + WALL_M, sy, h))
                for door_list, below in ((doors_low, True), (doors_high, False)):
                    door = float(np.round(self.rng.uniform(a + 0.6, b - 0.6 - DOOR_M), 2))
                    door_list.append(door)
                    if below:
                        self.room(a, b, 0.0, cy, door, door_at_y0=False)
                    else:
                        self.room(a, b, cy + CORRIDOR_M + WALL_M, sy, door, door_at_y0=True)
        for lo, hi in segments:  # the corridor's walls, broken by the doorways and the cross corridor
            self.x_wall_with_doors(cy, lo, hi, [d for d in doors_low if lo <= d < hi])
            self.x_wall_with_doors(cy + CORRIDOR_M, lo, hi, [d for d in doors_high if lo <= d < hi])
        if cx is not None:  # the cross corridor's walls are the rooms' end walls
            for x in (cx, cx + CORRIDOR_M - WALL_M):
                self.wall((x, 0.0, 0.0), (x + WALL_M, cy, h))
                self.wall((x, cy + CORRIDOR_M + WALL_M, 0.0), (x + WALL_M, sy, h))
        middle = cy + WALL_M + (CORRIDOR_M - WALL_M) / 2
        count = max(2, int(sx // CORRIDOR_STATION_EVERY_M))
        self.stations += [(float(x), middle, 0.3) for x in np.linspace(1.5, sx - 1.5, count)]
        if cx is not None:
            across = cx + CORRIDOR_M / 2
            for y in np.arange(2.0, sy - 1.5, CORRIDOR_STATION_EVERY_M):
                if abs(y - middle) > 2.0:
                    self.stations.append((across, float(y), 0.3))
        return World(
            f"procedural-floor:{self.seed}" + ("" if self.given_size is None else f":{sx:g}x{sy:g}"),
            self.size,
            self.objects,
            camera_stations=self.stations,
            camera_frames=FRAMES_PER_STATION * len(self.stations),
        )


def procedural_floor(seed: int, size_m: tuple[float, float] | None = None) -> World:
    return _Floor(seed, size_m).build()
