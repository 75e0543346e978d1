"""The built-in worlds, by name. Objects carry COCO class names (tv, couch, chair, ...)."""

from collections.abc import Callable

from liftnav.sim.world import World, WorldObject, box, cylinder, room_structure, sphere


def _table_legs(x0, y0, x1, y1, height_m, inset_m=0.05, radius_m=0.03):
    return [
        cylinder((x, y, 0.0), radius_m, height_m)
        for x in (x0 + inset_m, x1 - inset_m)
        for y in (y0 + inset_m, y1 - inset_m)
    ]


def _chair(obj_id: int, x0: float, y0: float, back_at_high_y: bool) -> WorldObject:
    x1, y1 = x0 + 0.45, y0 + 0.45
    back_y0 = y1 - 0.05 if back_at_high_y else y0
    parts = [
        box((x0, y0, 0.42), (x1, y1, 0.47)),
        box((x0, back_y0, 0.47), (x1, back_y0 + 0.05, 0.92)),
        *_table_legs(x0, y0, x1, y1, 0.42, inset_m=0.04, radius_m=0.02),
    ]
    return WorldObject(obj_id, "chair", parts, (150, 70, 50))


def _couch(obj_id: int, x0: float, y0: float) -> WorldObject:
    """A 2 x 0.9 m couch with its back at y0, facing +y. Parts touch but never overlap, so the
    mesh's inside is well defined (signed distances by ray parity)."""
    x1, y1 = x0 + 2.0, y0 + 0.9
    parts = [
        box((x0, y0, 0.0), (x1, y1, 0.45)),
        box((x0, y0, 0.45), (x1, y0 + 0.22, 0.90)),
        box((x0, y0 + 0.22, 0.45), (x0 + 0.2, y1, 0.65)),
        box((x1 - 0.2, y0 + 0.22, 0.45), (x1, y1, 0.65)),
    ]
    return WorldObject(obj_id, "couch", parts, (60, 90, 160))


def _dining_table(obj_id: int, x0: float, y0: float, x1: float, y1: float) -> WorldObject:
    return WorldObject(
        obj_id,
        "dining table",
        [box((x0, y0, 0.72), (x1, y1, 0.76)), *_table_legs(x0, y0, x1, y1, 0.72)],
        (140, 100, 60),
    )


def _tv_on_wall(obj_id: int, x0: float, wall_y: float) -> WorldObject:
    return WorldObject(obj_id, "tv", [box((x0, wall_y - 0.10, 1.00), (x0 + 1.2, wall_y - 0.04, 1.70))], (25, 25, 30))


def _potted_plant(obj_id: int, x: float, y: float) -> WorldObject:
    return WorldObject(
        obj_id, "potted plant", [cylinder((x, y, 0.0), 0.18, 0.40), sphere((x, y, 0.72), 0.32)], (50, 140, 60)
    )


def _refrigerator(obj_id: int, x0: float, y0: float) -> WorldObject:
    return WorldObject(obj_id, "refrigerator", [box((x0, y0, 0.0), (x0 + 0.7, y0 + 0.7, 1.80))], (225, 228, 232))


def _bed(obj_id: int, x0: float, y0: float) -> WorldObject:
    parts = [box((x0, y0, 0.0), (x0 + 2.0, y0 + 1.6, 0.50)), box((x0, y0, 0.50), (x0 + 0.08, y0 + 1.6, 1.10))]
    return WorldObject(obj_id, "bed", parts, (200, 180, 220))


def demo_world() -> World:
    """A 6 x 5 x 2.7 m living room: a wall-mounted tv, a couch facing it, a dining table with
    two chairs, a potted plant and a refrigerator."""
    size = (6.0, 5.0, 2.7)
    structure = room_structure(size)
    n = len(structure) + 1
    furniture = [
        _tv_on_wall(n, 2.4, 5.0),
        _couch(n + 1, 2.1, 1.0),
        _dining_table(n + 2, 0.6, 3.2, 1.8, 4.2),
        _chair(n + 3, 0.95, 2.6, back_at_high_y=False),
        _chair(n + 4, 1.05, 4.35, back_at_high_y=True),
        _potted_plant(n + 5, 5.35, 4.35),
        _refrigerator(n + 6, 5.25, 0.10),
    ]
    return World("demo", size, structure + furniture)


def hall_world() -> World:
    """A 10 x 8 x 3 m open-plan flat (the mapper's memory target): tv, two couches, a dining table
    with four chairs, a bed, two potted plants and a refrigerator."""
    size = (10.0, 8.0, 3.0)
    structure = room_structure(size)
    n = len(structure) + 1
    furniture = [
        _tv_on_wall(n, 4.4, 8.0),
        _couch(n + 1, 4.0, 5.2),
        _couch(n + 2, 1.0, 3.2),
        _dining_table(n + 3, 7.0, 1.0, 8.4, 2.0),
        _chair(n + 4, 7.1, 0.4, back_at_high_y=False),
        _chair(n + 5, 7.8, 0.4, back_at_high_y=False),
        _chair(n + 6, 7.1, 2.15, back_at_high_y=True),
        _chair(n + 7, 7.8, 2.15, back_at_high_y=True),
        _bed(n + 8, 0.2, 0.3),
        _potted_plant(n + 9, 9.5, 4.5),
        _potted_plant(n + 10, 0.5, 7.5),
        _refrigerator(n + 11, 9.2, 7.2),
    ]
    return World("hall", size, structure + furniture, camera_orbit_radius_m=1.5)


WORLDS: dict[str, Callable[[], World]] = {"demo": demo_world, "hall": hall_world}


def build_world(name: str) -> World:
    try:
        return WORLDS[name]()
    except KeyError:
        raise ValueError(f"unknown world {name!r}; built-in worlds: {', '.join(sorted(WORLDS))}") from None
