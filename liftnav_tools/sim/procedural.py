"""Procedural worlds (`procedural:SEED`): a new Replica-like room from any seed, so that figures
can be taken on worlds nobody tuned for.

A room of 5-10 x 4-8 x 2.5-3 m, split by a wall with a 1 m doorway half of the time (when it is
7 m or longer), with 8-20 objects: a tv (and often a clock) flush on the walls, furniture that
stands against a wall (couch, bed, refrigerator, bookshelf, oven, sink, toilet, a desk with a
laptop and a chair) and furniture that stands free (a dining table with chairs, benches, plants,
chairs). Footprints keep 0.7 m from each other and from the doorway, so every part of the floor
stays reachable for a 0.2 m robot. Camera stations sit at least 0.9 m from walls and tall
furniture, one per room and one more in a large room.
"""

from dataclasses import dataclass

import numpy as np

from liftnav_tools.sim import furniture as f
from liftnav_tools.sim.furniture import Footprint
from liftnav_tools.sim.world import World, WorldObject, room_structure

CLEARANCE_M = 0.7  # between footprints: a corridor a 0.2 m robot with its 1.5 r margin can use
TALL_M = 0.95  # objects above this would collide with a tv hung at 1.0 m


@dataclass
class _Rect:
    x0: float
    y0: float
    x1: float
    y1: float
    tall: bool = True
    wall_strip: bool = False  # the strip under a wall-mounted object: only tall furniture conflicts

    def overlaps(self, other: "_Rect", margin_m: float) -> bool:
        return not (
            self.x1 + margin_m <= other.x0
            or other.x1 + margin_m <= self.x0
            or self.y1 + margin_m <= other.y0
            or other.y1 + margin_m <= self.y0
        )


class _Layout:
    def __init__(self, rng: np.random.Generator, size_m) -> None:
        self.rng, self.size = rng, size_m
        self.rects: list[_Rect] = []
        self.objects: list[WorldObject] = []
        self.next_id = 0

    def new_id(self) -> int:
        self.next_id += 1
        return self.next_id - 1

    def fits(self, rect: _Rect, margin_m: float = CLEARANCE_M) -> bool:
        sx, sy, _ = self.size
        if rect.x0 < 0.0 or rect.y0 < 0.0 or rect.x1 > sx or rect.y1 > sy:
            return False
        for other in self.rects:
            if other.wall_strip and not rect.tall:
                continue
            if rect.overlaps(other, 0.1 if other.wall_strip else margin_m):
                return False
        return True

    def against_wall(self, width_m: float, depth_m: float, *, tall: bool) -> Footprint | None:
        """A footprint with its back against a random wall, front facing into the room."""
        sx, sy, _ = self.size
        for _ in range(60):
            wall = self.rng.choice(["x=0", "x=max", "y=0", "y=max"])
            if wall in ("y=0", "y=max"):
                if sx - width_m - 0.2 <= 0.1:
                    continue
                a = self.rng.uniform(0.1, sx - width_m - 0.1)
                y0 = 0.05 if wall == "y=0" else sy - 0.05 - depth_m
                fp = Footprint(a, y0, a + width_m, y0 + depth_m, "+y" if wall == "y=0" else "-y")
            else:
                if sy - width_m - 0.2 <= 0.1:
                    continue
                a = self.rng.uniform(0.1, sy - width_m - 0.1)
                x0 = 0.05 if wall == "x=0" else sx - 0.05 - depth_m
                fp = Footprint(x0, a, x0 + depth_m, a + width_m, "+x" if wall == "x=0" else "-x")
            rect = _Rect(fp.x0, fp.y0, fp.x1, fp.y1, tall)
            if self.fits(rect):
                self.rects.append(rect)
                return fp
        return None

    def free_standing(self, width_m: float, depth_m: float, *, tall: bool, margin_m: float = 0.9):
        sx, sy, _ = self.size
        for _ in range(60):
            facing = str(self.rng.choice(["+x", "-x", "+y", "-y"]))
            w, d = (width_m, depth_m) if facing in ("+y", "-y") else (depth_m, width_m)
            if sx - w - 2 * margin_m <= 0 or sy - d - 2 * margin_m <= 0:
                return None
            x0, y0 = self.rng.uniform(margin_m, sx - w - margin_m), self.rng.uniform(margin_m, sy - d - margin_m)
            rect = _Rect(x0, y0, x0 + w, y0 + d, tall)
            if self.fits(rect):
                self.rects.append(rect)
                return Footprint(x0, y0, x0 + w, y0 + d, facing)
        return None


def _wall_objects(layout: _Layout) -> None:
    """A tv, and a clock two times in three, flush on walls; the strip below a tv is kept free of
    tall furniture."""
    sx, sy, _ = layout.size
    for label, width, z, chance in (("tv", 1.2, (1.0, 1.7), 1.0), ("clock", 0.3, (1.9, 2.2), 0.67)):
        if layout.rng.random() > chance:
            continue
        for _ in range(40):
            wall = str(layout.rng.choice(["x=0", "x=max", "y=0", "y=max"]))
            length = sx if wall.startswith("y") else sy
            a = layout.rng.uniform(0.3, length - width - 0.3)
            strip = {
                "y=0": _Rect(a, 0.0, a + width, 0.15),
                "y=max": _Rect(a, sy - 0.15, a + width, sy),
                "x=0": _Rect(0.0, a, 0.15, a + width),
                "x=max": _Rect(sx - 0.15, a, sx, a + width),
            }[wall]
            strip.wall_strip = True
            if all(not strip.overlaps(r, 0.1) for r in layout.rects):
                layout.rects.append(strip)
                layout.objects.append(f.on_wall(layout.new_id(), label, wall, (a, a + width), z, layout.size))
                break


def _dining_set(layout: _Layout) -> None:
    w, d = layout.rng.uniform(1.2, 1.6), layout.rng.uniform(0.8, 1.0)
    group = layout.free_standing(w, d + 1.1, tall=False, margin_m=1.0)  # the table and a chair row each side
    if group is None:
        return
    along_x = group.facing in ("+y", "-y")
    x0, y0 = group.x0, group.y0
    if along_x:
        table = Footprint(x0, y0 + 0.55, x0 + w, y0 + 0.55 + d)
    else:
        table = Footprint(x0 + 0.55, y0, x0 + 0.55 + d, y0 + w)
    layout.objects.append(f.table(layout.new_id(), table))
    for k in range(2 if w < 1.4 else 4):
        u = (0.2 if k % 2 == 0 else w - 0.65) if w >= 1.4 else (w / 2 - 0.225)
        if along_x:
            low = k < 2 if w >= 1.4 else k == 0
            y = y0 + 0.05 if low else y0 + 0.55 + d + 0.05
            fp = Footprint(x0 + u, y, x0 + u + 0.45, y + 0.45, "+y" if low else "-y")
        else:
            low = k < 2 if w >= 1.4 else k == 0
            x = x0 + 0.05 if low else x0 + 0.55 + d + 0.05
            fp = Footprint(x, y0 + u, x + 0.45, y0 + u + 0.45, "+x" if low else "-x")
        layout.objects.append(f.chair(layout.new_id(), fp))


def _desk_set(layout: _Layout) -> None:
    w, d = layout.rng.uniform(1.2, 1.4), 0.65
    group = layout.against_wall(w, d + 0.6, tall=False)
    if group is None:
        return
    local = Footprint(group.x0, group.y0, group.x1, group.y1, group.facing)
    desk_corners = [local.world_xy(0, 0), local.world_xy(w, d)]
    desk = Footprint(*np.min(desk_corners, axis=0), *np.max(desk_corners, axis=0))
    layout.objects.append(f.table(layout.new_id(), desk, height_m=0.74))
    laptop_corners = [local.world_xy(w / 2 - 0.17, 0.15), local.world_xy(w / 2 + 0.17, 0.4)]
    laptop = Footprint(*np.min(laptop_corners, axis=0), *np.max(laptop_corners, axis=0), group.facing)
    layout.objects.append(f.laptop(layout.new_id(), laptop, on_z_m=0.74))
    chair_corners = [local.world_xy(w / 2 - 0.225, d + 0.1), local.world_xy(w / 2 + 0.225, d + 0.55)]
    facing = {"+y": "-y", "-y": "+y", "+x": "-x", "-x": "+x"}[group.facing]  # the chair faces the desk
    chair = Footprint(*np.min(chair_corners, axis=0), *np.max(chair_corners, axis=0), facing)
    layout.objects.append(f.chair(layout.new_id(), chair))


_AGAINST_WALL = [
    # (weight, width, depth, tall, builder)
    (3, 2.0, 0.9, False, f.couch),
    (2, 1.6, 2.0, True, f.bed),
    (2, 0.7, 0.7, True, f.refrigerator),
    (3, 1.0, 0.4, True, f.bookshelf),
    (1, 0.6, 0.6, False, lambda i, fp: f.cabinet(i, fp, "oven", (60, 60, 65))),
    (1, 1.2, 0.6, False, lambda i, fp: f.cabinet(i, fp, "sink", (200, 200, 205))),
    (1, 0.4, 0.7, False, f.toilet),
]


def furnish(layout: _Layout, target: int) -> list[WorldObject]:
    """Furniture (sets, against walls, free standing) until the layout holds `target` objects or
    60 attempts; the layout's objects. Rectangles already in the layout (doorways) are kept clear."""
    rng = layout.rng
    weights = np.array([w for w, *_ in _AGAINST_WALL], float)
    attempts = 0
    while len(layout.objects) < target and attempts < 60:
        attempts += 1
        kind = rng.random()
        if kind < 0.15:
            _dining_set(layout)
        elif kind < 0.27:
            _desk_set(layout)
        elif kind < 0.65:
            _, w, d, tall, build = _AGAINST_WALL[rng.choice(len(_AGAINST_WALL), p=weights / weights.sum())]
            fp = layout.against_wall(w, d, tall=tall)
            if fp is not None:
                layout.objects.append(build(layout.new_id(), fp))
        elif kind < 0.85:
            fp = layout.free_standing(0.7, 0.7, tall=False)
            if fp is not None:
                layout.objects.append(f.potted_plant(layout.new_id(), (fp.x0 + fp.x1) / 2, (fp.y0 + fp.y1) / 2))
        else:
            fp = layout.free_standing(1.2, 0.4, tall=False)
            if fp is not None:
                layout.objects.append(f.bench(layout.new_id(), fp))
    return layout.objects


def procedural_world(seed: int) -> World:
    rng = np.random.default_rng([seed, 20261214])
    sx = float(np.round(rng.uniform(5.0, 10.0), 1))
    sy = float(np.round(rng.uniform(4.0, min(8.0, sx)), 1))
    size = (sx, sy, float(np.round(rng.uniform(2.5, 3.0), 1)))
    structure = room_structure(size)
    layout = _Layout(rng, size)
    layout.next_id = len(structure) + 1
    rooms = [(0.0, sx)]
    walls: list[WorldObject] = []
    if sx >= 7.0 and rng.random() < 0.5:
        wall_x = float(np.round(sx * rng.uniform(0.4, 0.6), 2))
        door_y = float(rng.uniform(0.6, sy - 1.6))
        for lo, hi in (
            ((wall_x, 0.0, 0.0), (wall_x + 0.1, door_y, size[2])),
            ((wall_x, door_y + 1.0, 0.0), (wall_x + 0.1, sy, size[2])),
            ((wall_x, door_y, 2.1), (wall_x + 0.1, door_y + 1.0, size[2])),
        ):
            walls.append(f.partition(layout.new_id(), lo, hi))
        layout.rects += [_Rect(wall_x, 0.0, wall_x + 0.1, door_y), _Rect(wall_x, door_y + 1.0, wall_x + 0.1, sy)]
        layout.rects.append(_Rect(wall_x - 0.8, door_y, wall_x + 0.9, door_y + 1.0, tall=True))  # keep the door clear
        rooms = [(0.0, wall_x), (wall_x + 0.1, sx)]
    _wall_objects(layout)
    target = int(rng.integers(8, 21))
    furniture = furnish(layout, target)[: max(target, 8)]
    stations = _stations(layout, rooms)
    return World(
        f"procedural:{seed}",
        size,
        structure + walls + furniture,
        camera_stations=stations,
        camera_frames=max(120, 90 * len(stations)),
    )


def _stations(layout: _Layout, rooms: list[tuple[float, float]]) -> list[tuple[float, float, float]]:
    sx, sy, _ = layout.size
    tall = [r for r in layout.rects if r.tall]
    stations = []
    for x_lo, x_hi in rooms:
        xs, ys = np.meshgrid(np.arange(x_lo + 0.9, x_hi - 0.89, 0.25), np.arange(0.9, sy - 0.89, 0.25))
        candidates = np.stack([xs.ravel(), ys.ravel()], axis=1)
        for r in tall:
            gap = np.maximum(np.maximum([r.x0, r.y0] - candidates, candidates - [r.x1, r.y1]), 0.0)
            candidates = candidates[np.linalg.norm(gap, axis=1) >= 0.9]
        if len(candidates) == 0:
            candidates = np.array([[(x_lo + x_hi) / 2, sy / 2]])
        centre = np.array([(x_lo + x_hi) / 2, sy / 2])
        first = candidates[np.argmin(np.linalg.norm(candidates - centre, axis=1))]
        stations.append((float(first[0]), float(first[1]), 0.5))
        if (x_hi - x_lo) * sy > 25.0:
            second = candidates[np.argmax(np.linalg.norm(candidates - first, axis=1))]
            if np.linalg.norm(second - first) > 2.0:
                stations.append((float(second[0]), float(second[1]), 0.5))
    return stations
