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


def demo_world() -> World:
    """A 6 x 5 x 2.7 m living room: a wall-mounted tv, a couch facing it, a dining table with
    two chairs, a potted plant and a refrigerator."""
    size = (6.0, 5.0, 2.7)
    structure = room_structure(size)
    n = len(structure) + 1
    furniture = [
        WorldObject(n, "tv", [box((2.4, 4.90, 1.00), (3.6, 4.96, 1.70))], (25, 25, 30)),
        WorldObject(
            n + 1,
            "couch",
            [
                box((2.1, 1.0, 0.0), (4.1, 1.9, 0.45)),
                box((2.1, 1.0, 0.45), (4.1, 1.22, 0.90)),
                box((2.1, 1.0, 0.45), (2.3, 1.9, 0.65)),
                box((3.9, 1.0, 0.45), (4.1, 1.9, 0.65)),
            ],
            (60, 90, 160),
        ),
        WorldObject(
            n + 2,
            "dining table",
            [box((0.6, 3.2, 0.72), (1.8, 4.2, 0.76)), *_table_legs(0.6, 3.2, 1.8, 4.2, 0.72)],
            (140, 100, 60),
        ),
        _chair(n + 3, 0.95, 2.6, back_at_high_y=False),
        _chair(n + 4, 1.05, 4.35, back_at_high_y=True),
        WorldObject(
            n + 5,
            "potted plant",
            [cylinder((5.35, 4.35, 0.0), 0.18, 0.40), sphere((5.35, 4.35, 0.72), 0.32)],
            (50, 140, 60),
        ),
        WorldObject(n + 6, "refrigerator", [box((5.25, 0.10, 0.0), (5.95, 0.80, 1.80))], (225, 228, 232)),
    ]
    return World("demo", size, structure + furniture)


WORLDS: dict[str, Callable[[], World]] = {"demo": demo_world}


def build_world(name: str) -> World:
    try:
        return WORLDS[name]()
    except KeyError:
        raise ValueError(f"unknown world {name!r}; built-in worlds: {', '.join(sorted(WORLDS))}") from None
