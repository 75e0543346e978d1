"""Furniture of COCO classes built from primitives, placed by footprint and facing direction.

Each builder takes the object's id, its footprint on the floor (x0, y0, x1, y1, metres, world
frame) and the direction its front faces ("+x", "-x", "+y", "-y"; the back is on the opposite
side, against a wall for a couch or a bed). Parts touch but never overlap, so every mesh's
inside is well defined. Sizes are those of common furniture (IKEA-like).
"""

from dataclasses import dataclass

import numpy as np

from liftnav_tools.sim.world import Part, WorldObject, box, cylinder, sphere

FACINGS = ("+x", "-x", "+y", "-y")


@dataclass(frozen=True)
class Footprint:
    x0: float
    y0: float
    x1: float
    y1: float
    facing: str = "+y"

    def __post_init__(self) -> None:
        if self.facing not in FACINGS:
            raise ValueError(f"facing must be one of {FACINGS}, got {self.facing!r}")
        if self.x1 <= self.x0 or self.y1 <= self.y0:
            raise ValueError(f"footprint {self} has no area")

    @property
    def width_m(self) -> float:
        """Along the front."""
        return self.x1 - self.x0 if self.facing in ("+y", "-y") else self.y1 - self.y0

    @property
    def depth_m(self) -> float:
        """From the back to the front."""
        return self.y1 - self.y0 if self.facing in ("+y", "-y") else self.x1 - self.x0

    def world_xy(self, u_m: float, v_m: float) -> tuple[float, float]:
        """A point u along the front (from its left end seen from behind) and v from the back."""
        if self.facing == "+y":
            return self.x0 + u_m, self.y0 + v_m
        if self.facing == "-y":
            return self.x1 - u_m, self.y1 - v_m
        if self.facing == "+x":
            return self.x0 + v_m, self.y1 - u_m
        return self.x1 - v_m, self.y0 + u_m

    def box(self, u0: float, v0: float, z0: float, u1: float, v1: float, z1: float) -> Part:
        """A box given in the object's frame (u along the front, v from the back, z up)."""
        a, b = self.world_xy(u0, v0), self.world_xy(u1, v1)
        return box((min(a[0], b[0]), min(a[1], b[1]), z0), (max(a[0], b[0]), max(a[1], b[1]), z1))


def _legs(fp: Footprint, height_m: float, *, inset_m: float = 0.05, radius_m: float = 0.03) -> list[Part]:
    return [
        cylinder((*fp.world_xy(u, v), 0.0), radius_m, height_m)
        for u in (inset_m, fp.width_m - inset_m)
        for v in (inset_m, fp.depth_m - inset_m)
    ]


def table(obj_id: int, fp: Footprint, *, height_m: float = 0.76, label: str = "dining table") -> WorldObject:
    """A top on four legs: a spline can pass over it or under it."""
    top = fp.box(0, 0, height_m - 0.04, fp.width_m, fp.depth_m, height_m)
    return WorldObject(obj_id, label, [top, *_legs(fp, height_m - 0.04)], (140, 100, 60))


def chair(obj_id: int, fp: Footprint) -> WorldObject:
    """A seat at 0.42-0.47 m with its back on the footprint's back side."""
    w, d = fp.width_m, fp.depth_m
    parts = [
        fp.box(0, 0, 0.42, w, d, 0.47),
        fp.box(0, 0, 0.47, w, 0.05, 0.92),
        *_legs(fp, 0.42, inset_m=0.04, radius_m=0.02),
    ]
    return WorldObject(obj_id, "chair", parts, (150, 70, 50))


def couch(obj_id: int, fp: Footprint) -> WorldObject:
    """Seat, back and two arms; its centroid lies deep inside."""
    w, d = fp.width_m, fp.depth_m
    parts = [
        fp.box(0, 0, 0.0, w, d, 0.45),
        fp.box(0, 0, 0.45, w, 0.22, 0.90),
        fp.box(0, 0.22, 0.45, 0.2, d, 0.65),
        fp.box(w - 0.2, 0.22, 0.45, w, d, 0.65),
    ]
    return WorldObject(obj_id, "couch", parts, (60, 90, 160))


def bed(obj_id: int, fp: Footprint) -> WorldObject:
    """Mattress on a base with a headboard at the back (against a wall)."""
    w, d = fp.width_m, fp.depth_m
    parts = [fp.box(0, 0.08, 0.0, w, d, 0.50), fp.box(0, 0, 0.0, w, 0.08, 1.10)]
    return WorldObject(obj_id, "bed", parts, (200, 180, 220))


def refrigerator(obj_id: int, fp: Footprint) -> WorldObject:
    return WorldObject(obj_id, "refrigerator", [fp.box(0, 0, 0.0, fp.width_m, fp.depth_m, 1.80)], (225, 228, 232))


def bookshelf(obj_id: int, fp: Footprint, *, height_m: float = 2.0) -> WorldObject:
    """A tall shelf full of books (COCO "book"): an obstacle to go around, not over."""
    w, d = fp.width_m, fp.depth_m
    parts = [fp.box(0, 0, 0.0, w, 0.03, height_m)]  # back panel
    for k in range(5):
        z0 = k * height_m / 5
        parts.append(fp.box(0, 0.03, z0, w, d, z0 + 0.03))  # board
        parts.append(fp.box(0.03, 0.03, z0 + 0.03, w - 0.03, d - 0.05, z0 + height_m / 5 - 0.08))  # books
    return WorldObject(obj_id, "book", parts, (120, 60, 40))


def cabinet(obj_id: int, fp: Footprint, label: str, color_rgb, *, height_m: float = 0.9) -> WorldObject:
    """A base cabinet: an oven, a sink (with a basin rim) or a plain counter."""
    parts = [fp.box(0, 0, 0.0, fp.width_m, fp.depth_m, height_m)]
    return WorldObject(obj_id, label, parts, color_rgb)


def microwave(obj_id: int, fp: Footprint, *, on_z_m: float) -> WorldObject:
    return WorldObject(obj_id, "microwave", [fp.box(0, 0, on_z_m, fp.width_m, fp.depth_m, on_z_m + 0.30)], (70, 70, 75))


def laptop(obj_id: int, fp: Footprint, *, on_z_m: float) -> WorldObject:
    """An open laptop: a base and a raised screen at its back."""
    w, d = fp.width_m, fp.depth_m
    parts = [fp.box(0, 0.02, on_z_m, w, d, on_z_m + 0.02), fp.box(0, 0, on_z_m, w, 0.02, on_z_m + 0.24)]
    return WorldObject(obj_id, "laptop", parts, (40, 40, 45))


def bench(obj_id: int, fp: Footprint) -> WorldObject:
    top = fp.box(0, 0, 0.40, fp.width_m, fp.depth_m, 0.45)
    return WorldObject(obj_id, "bench", [top, *_legs(fp, 0.40, radius_m=0.025)], (110, 80, 50))


def toilet(obj_id: int, fp: Footprint) -> WorldObject:
    w, d = fp.width_m, fp.depth_m
    parts = [fp.box(0, 0, 0.0, w, 0.2, 0.80), fp.box(0.05, 0.2, 0.0, w - 0.05, d, 0.42)]
    return WorldObject(obj_id, "toilet", parts, (240, 240, 240))


def potted_plant(obj_id: int, x: float, y: float) -> WorldObject:
    parts = [cylinder((x, y, 0.0), 0.18, 0.40), sphere((x, y, 0.72), 0.32)]
    return WorldObject(obj_id, "potted plant", parts, (50, 140, 60))


def on_wall(obj_id: int, label: str, wall: str, along_m: tuple[float, float], z_m: tuple[float, float], room_size_m):
    """A flat object flush against a wall ("x=0", "x=max", "y=0", "y=max"): a tv (6 cm thick,
    4 cm from the wall) or a clock."""
    sx, sy, _ = room_size_m
    thickness = {"tv": (0.04, 0.10), "clock": (0.0, 0.05)}[label]
    color = {"tv": (25, 25, 30), "clock": (230, 230, 210)}[label]
    (a0, a1), (z0, z1), (t0, t1) = along_m, z_m, thickness
    if wall == "y=max":
        lo, hi = (a0, sy - t1, z0), (a1, sy - t0, z1)
    elif wall == "y=0":
        lo, hi = (a0, t0, z0), (a1, t1, z1)
    elif wall == "x=0":
        lo, hi = (t0, a0, z0), (t1, a1, z1)
    elif wall == "x=max":
        lo, hi = (sx - t1, a0, z0), (sx - t0, a1, z1)
    else:
        raise ValueError(f"unknown wall {wall!r}")
    return WorldObject(obj_id, label, [box(lo, hi)], color)


def partition(obj_id: int, lo, hi) -> WorldObject:
    """An interior wall (structure): floor to ceiling, or as given."""
    return WorldObject(obj_id, "wall", [box(np.asarray(lo, float), np.asarray(hi, float))], (205, 200, 190), True)
