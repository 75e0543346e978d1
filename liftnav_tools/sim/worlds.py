"""The built-in worlds, by name, and procedural ones (`procedural:SEED`, procedural.py; floors of
rooms off corridors, `procedural-floor:SEED`, procedural_floor.py).

Replica-like rooms and offices of 5-10 m with 8-20 objects of COCO classes: two rooms joined by
a doorway (`two_rooms`), corridors where most straight lines are blocked (`maze`), low tables a
trajectory can pass over and tall shelves it must pass around (`office`, `kitchen`), objects
flush against walls (every tv, the clocks) and large ones whose centroid lies deep inside (bed,
couch). Interior walls are structure, not goals. Two are crowded (neighbours of one
class that must stay separate instances): chairs 0.1 m apart down two long tables (`banquet`) and
in rows (`lecture`).
"""

from collections.abc import Callable
from pathlib import Path

from liftnav_tools.sim import furniture as f
from liftnav_tools.sim.furniture import Footprint as F
from liftnav_tools.sim.world import World, room_structure


class _Ids:
    """Instance ids from after the room's structure on."""

    def __init__(self, first: int) -> None:
        self.next = first

    def __call__(self) -> int:
        self.next += 1
        return self.next - 1


def _room(size_m) -> tuple[list, _Ids]:
    """The room's structure (floor, ceiling, walls) and the ids for what comes next."""
    structure = room_structure(size_m)
    return structure, _Ids(len(structure) + 1)


def demo_world() -> World:
    """A 6 x 5 x 2.7 m living room: a wall-mounted tv, a couch facing it, a dining table with
    two chairs, a potted plant, a refrigerator and a bench."""
    size = (6.0, 5.0, 2.7)
    structure, i = _room(size)
    furniture = [
        f.on_wall(i(), "tv", "y=max", (2.4, 3.6), (1.0, 1.7), size),
        f.couch(i(), F(2.1, 1.0, 4.1, 1.9, "+y")),
        f.table(i(), F(0.6, 3.2, 1.8, 4.2)),
        f.chair(i(), F(0.95, 2.6, 1.4, 3.05, "+y")),
        f.chair(i(), F(1.05, 4.35, 1.5, 4.8, "-y")),
        f.potted_plant(i(), 5.35, 4.35),
        f.refrigerator(i(), F(5.25, 0.10, 5.95, 0.80, "-x")),
        f.bench(i(), F(0.3, 0.3, 1.5, 0.7, "+y")),
    ]
    return World("demo", size, structure + furniture, camera_stations=[(3.0, 2.8, 0.6)])


def hall_world() -> World:
    """A 10 x 8 x 3 m open-plan flat (the mapper's memory target): tv, two couches, a dining table
    with four chairs, a bed, two potted plants and a refrigerator."""
    size = (10.0, 8.0, 3.0)
    structure, i = _room(size)
    furniture = [
        f.on_wall(i(), "tv", "y=max", (4.4, 5.6), (1.0, 1.7), size),
        f.couch(i(), F(4.0, 5.2, 6.0, 6.1, "+y")),
        f.couch(i(), F(1.0, 3.2, 3.0, 4.1, "+y")),
        f.table(i(), F(7.0, 1.0, 8.4, 2.0)),
        f.chair(i(), F(7.1, 0.4, 7.55, 0.85, "+y")),
        f.chair(i(), F(7.8, 0.4, 8.25, 0.85, "+y")),
        f.chair(i(), F(7.1, 2.15, 7.55, 2.6, "-y")),
        f.chair(i(), F(7.8, 2.15, 8.25, 2.6, "-y")),
        f.bed(i(), F(0.2, 0.3, 2.2, 1.9, "+x")),
        f.potted_plant(i(), 9.5, 4.5),
        f.potted_plant(i(), 0.5, 7.5),
        f.refrigerator(i(), F(9.2, 7.2, 9.9, 7.9, "-y")),
    ]
    return World("hall", size, structure + furniture, camera_stations=[(5.0, 4.3, 1.5)])


def two_rooms_world() -> World:
    """A 9 x 5 x 2.8 m flat: a living room and a bedroom joined by a 1 m doorway (2.1 m high)."""
    size = (9.0, 5.0, 2.8)
    structure, i = _room(size)
    wall = [
        f.partition(i(), (4.45, 0.0, 0.0), (4.55, 2.0, 2.8)),
        f.partition(i(), (4.45, 3.0, 0.0), (4.55, 5.0, 2.8)),
        f.partition(i(), (4.45, 2.0, 2.1), (4.55, 3.0, 2.8)),  # the lintel
    ]
    furniture = [
        f.on_wall(i(), "tv", "y=max", (1.6, 2.8), (1.0, 1.7), size),
        f.couch(i(), F(1.2, 1.2, 3.2, 2.1, "+y")),
        f.potted_plant(i(), 0.4, 4.5),
        f.bench(i(), F(0.2, 0.3, 1.4, 0.7, "+y")),
        f.on_wall(i(), "clock", "x=0", (2.2, 2.5), (1.9, 2.2), size),
        f.bed(i(), F(6.4, 3.0, 8.0, 4.95, "-y")),
        f.on_wall(i(), "tv", "y=0", (6.6, 7.8), (1.0, 1.7), size),
        f.chair(i(), F(8.3, 0.4, 8.75, 0.85, "+y")),
        f.bookshelf(i(), F(4.6, 0.05, 5.6, 0.45, "+y")),
        f.potted_plant(i(), 8.6, 2.4),
    ]
    stations = [(2.4, 3.2, 0.5), (6.6, 1.8, 0.5)]
    return World("two_rooms", size, structure + wall + furniture, camera_stations=stations, camera_frames=180)


def office_world() -> World:
    """An 8 x 6 x 2.8 m office: four desks with laptops and chairs, monitors on the walls, tall
    bookshelves to go around, a kitchenette with a refrigerator, plants."""
    size = (8.0, 6.0, 2.8)
    structure, i = _room(size)
    furniture = []
    for x0, y0 in ((1.0, 1.0), (3.2, 1.0), (1.0, 3.6), (3.2, 3.6)):
        furniture += [
            f.table(i(), F(x0, y0, x0 + 1.4, y0 + 0.7), height_m=0.74),
            f.laptop(i(), F(x0 + 0.5, y0 + 0.2, x0 + 0.85, y0 + 0.45, "-y"), on_z_m=0.74),
            f.chair(i(), F(x0 + 0.45, y0 + 0.85, x0 + 0.9, y0 + 1.3, "-y")),
        ]
    furniture += [
        f.on_wall(i(), "tv", "x=max", (2.4, 3.6), (1.1, 1.8), size),
        f.bookshelf(i(), F(5.6, 0.05, 6.6, 0.45, "+y")),
        f.bookshelf(i(), F(5.6, 5.55, 6.6, 5.95, "-y")),
        f.refrigerator(i(), F(7.25, 0.1, 7.95, 0.8, "-x")),
        f.potted_plant(i(), 0.4, 5.6),
        f.potted_plant(i(), 5.2, 3.0),
    ]
    stations = [(2.3, 2.7, 0.5), (6.4, 3.0, 0.5)]
    return World("office", size, structure + furniture, camera_stations=stations, camera_frames=180)


def maze_world() -> World:
    """An 8 x 6 x 2.7 m storage floor split by three floor-to-ceiling partitions into a
    serpentine: most straight lines between two points are blocked."""
    size = (8.0, 6.0, 2.7)
    structure, i = _room(size)
    walls = [
        f.partition(i(), (2.0, 0.0, 0.0), (2.1, 4.6, 2.7)),
        f.partition(i(), (4.0, 1.4, 0.0), (4.1, 6.0, 2.7)),
        f.partition(i(), (6.0, 0.0, 0.0), (6.1, 4.6, 2.7)),
    ]
    furniture = [
        f.bookshelf(i(), F(0.05, 0.6, 0.45, 1.6, "+x")),
        f.potted_plant(i(), 0.5, 5.4),
        f.bench(i(), F(2.3, 5.4, 3.5, 5.8, "-y")),
        f.chair(i(), F(3.4, 0.3, 3.85, 0.75, "+y")),
        f.refrigerator(i(), F(4.2, 5.2, 4.9, 5.9, "-y")),
        f.table(i(), F(4.4, 0.3, 5.6, 1.1)),
        f.bookshelf(i(), F(7.55, 2.0, 7.95, 3.0, "-x")),
        f.potted_plant(i(), 7.5, 0.5),
        f.on_wall(i(), "clock", "y=max", (6.8, 7.1), (1.9, 2.2), size),
    ]
    stations = [(1.0, 3.3, 0.4), (3.05, 2.6, 0.4), (5.05, 3.2, 0.4), (7.0, 4.2, 0.4)]
    return World("maze", size, structure + walls + furniture, camera_stations=stations, camera_frames=240)


def kitchen_world() -> World:
    """A 7 x 5 x 2.6 m kitchen-diner: a counter with an oven, a sink and a microwave along one
    wall, a refrigerator, a dining table with four chairs, a tv and a clock on the walls."""
    size = (7.0, 5.0, 2.6)
    structure, i = _room(size)
    furniture = [
        f.refrigerator(i(), F(0.1, 4.25, 0.8, 4.95, "-y")),
        f.cabinet(i(), F(0.9, 4.35, 1.5, 4.95, "-y"), "oven", (60, 60, 65)),
        f.cabinet(i(), F(1.5, 4.35, 2.7, 4.95, "-y"), "sink", (200, 200, 205)),
        f.microwave(i(), F(1.6, 4.55, 2.1, 4.9, "-y"), on_z_m=0.9),
        f.table(i(), F(2.6, 1.6, 4.2, 2.5)),
        f.chair(i(), F(2.8, 1.0, 3.25, 1.45, "+y")),
        f.chair(i(), F(3.55, 1.0, 4.0, 1.45, "+y")),
        f.chair(i(), F(2.8, 2.65, 3.25, 3.1, "-y")),
        f.chair(i(), F(3.55, 2.65, 4.0, 3.1, "-y")),
        f.on_wall(i(), "tv", "x=max", (1.8, 3.0), (1.0, 1.7), size),
        f.on_wall(i(), "clock", "y=0", (1.2, 1.5), (1.8, 2.1), size),
        f.potted_plant(i(), 6.5, 4.5),
        f.bench(i(), F(5.2, 0.2, 6.4, 0.6, "+y")),
    ]
    return World(
        "kitchen", size, structure + furniture, camera_stations=[(3.4, 3.6, 0.6), (5.6, 2.0, 0.5)], camera_frames=160
    )


def bedroom_world() -> World:
    """A 6 x 5 x 2.6 m bedroom: a double bed against the wall, a tv facing it, a desk with a
    laptop and a chair, a bookshelf, a couch, a bench at the bed's foot, a plant and a clock."""
    size = (6.0, 5.0, 2.6)
    structure, i = _room(size)
    furniture = [
        f.bed(i(), F(0.05, 1.4, 2.15, 3.0, "+x")),
        f.bench(i(), F(2.35, 1.6, 2.75, 2.8, "+x")),
        f.on_wall(i(), "tv", "x=max", (1.6, 2.8), (1.0, 1.7), size),
        f.table(i(), F(3.6, 4.2, 5.0, 4.9), height_m=0.74, label="dining table"),
        f.laptop(i(), F(4.1, 4.45, 4.45, 4.7, "-y"), on_z_m=0.74),
        f.chair(i(), F(4.1, 3.55, 4.55, 4.0, "+y")),
        f.bookshelf(i(), F(0.05, 4.0, 0.45, 4.95, "+x")),
        f.couch(i(), F(3.3, 0.05, 5.3, 0.95, "+y")),
        f.potted_plant(i(), 0.4, 0.4),
        f.on_wall(i(), "clock", "y=max", (2.0, 2.3), (1.8, 2.1), size),
    ]
    return World("bedroom", size, structure + furniture, camera_stations=[(3.3, 2.4, 0.6)])


def banquet_world() -> World:
    """Crowded: a 7 x 5 x 2.7 m dining room with two long tables end to end, 0.3 m
    apart, each with four chairs down either side 0.1 m apart (16 chairs), a tv and a plant."""
    size = (7.0, 5.0, 2.7)
    structure, i = _room(size)
    furniture = []
    for x0 in (1.0, 3.7):  # tables 2.3 m long, 0.3 m between them
        furniture.append(f.table(i(), F(x0, 2.1, x0 + 2.3, 2.9)))
        for k in range(4):
            cx = x0 + 0.05 + k * 0.55
            furniture.append(f.chair(i(), F(cx, 1.5, cx + 0.45, 1.95, "+y")))
            furniture.append(f.chair(i(), F(cx, 3.05, cx + 0.45, 3.5, "-y")))
    furniture += [f.on_wall(i(), "tv", "x=max", (2.0, 3.0), (1.0, 1.7), size), f.potted_plant(i(), 0.4, 4.6)]
    stations = [(2.2, 0.8, 0.4), (4.8, 0.8, 0.4), (2.2, 4.2, 0.4), (4.8, 4.2, 0.4)]  # (x, y, orbit radius)
    return World("banquet", size, structure + furniture, camera_stations=stations, camera_frames=240)


def lecture_world() -> World:
    """Crowded: a 7 x 6 x 3 m seminar room with four rows of five chairs, 0.1 m apart
    across a row and 0.5 m between rows, facing a tv, with a bench and a plant at the back."""
    size = (7.0, 6.0, 3.0)
    structure, i = _room(size)
    furniture = []
    for row in range(4):
        y0 = 1.6 + row * 0.95
        for k in range(5):
            x0 = 2.0 + k * 0.55
            furniture.append(f.chair(i(), F(x0, y0, x0 + 0.45, y0 + 0.45, "-y")))
    furniture += [
        f.on_wall(i(), "tv", "y=0", (2.8, 4.2), (1.0, 1.8), size),
        f.bench(i(), F(2.5, 5.4, 4.5, 5.8, "-y")),
        f.potted_plant(i(), 6.5, 5.5),
    ]
    stations = [(1.2, 1.2, 0.4), (5.8, 1.2, 0.4), (1.2, 4.6, 0.4), (5.8, 4.6, 0.4), (3.5, 0.8, 0.4)]
    return World("lecture", size, structure + furniture, camera_stations=stations, camera_frames=300)


WORLDS: dict[str, Callable[[], World]] = {
    "demo": demo_world,
    "hall": hall_world,
    "two_rooms": two_rooms_world,
    "office": office_world,
    "maze": maze_world,
    "kitchen": kitchen_world,
    "bedroom": bedroom_world,
    "banquet": banquet_world,
    "lecture": lecture_world,
}
PROCEDURAL_PREFIX = "procedural:"
FLOOR_PREFIX = "procedural-floor:"  # SEED[:WxH], a floor of rooms off corridors (procedural_floor.py)


def build_world(name: str, *, up_axis: str | None = None) -> World:
    """A built-in world by name, `procedural:SEED` (any integer seed), or a world folder (a
    directory with a mesh: mesh_world.py; up_axis overrides its world.json). A built-in name
    wins over a folder of that name in the working directory: write ./demo for the folder.
    `+people=N` after any of them has N people walk through it (people.py); `+changes`, its room
    changed during the run (scripted_changes.py)."""
    from liftnav_tools.sim.mesh_world import is_world_folder, load_world_folder
    from liftnav_tools.sim.scripted_changes import CHANGES_SUFFIX, with_changes

    if name.endswith(CHANGES_SUFFIX) and not Path(name).is_dir():
        return with_changes(build_world(name[: -len(CHANGES_SUFFIX)], up_axis=up_axis))

    base, plus, extras = name.partition(PEOPLE_SUFFIX)
    if plus and not (Path(name).is_dir() and base not in WORLDS):
        return with_people(build_world(base, up_axis=up_axis), extras)

    procedural = name.startswith((PROCEDURAL_PREFIX, FLOOR_PREFIX))
    if name not in WORLDS and not procedural and is_world_folder(name):
        return load_world_folder(name, up_axis=up_axis)
    if up_axis not in (None, "z"):
        raise ValueError(f"the built-in and procedural worlds have z up; --up-axis {up_axis} is for a world folder")
    if name.startswith(FLOOR_PREFIX):
        from liftnav_tools.sim.procedural_floor import parse_floor_name, procedural_floor

        return procedural_floor(*parse_floor_name(name))
    if procedural:
        from liftnav_tools.sim.procedural import procedural_world

        seed = name[len(PROCEDURAL_PREFIX) :]
        if not seed.isdigit():
            raise ValueError(
                f"a procedural world is named procedural:SEED with a non-negative integer seed, not {name!r}"
            )
        return procedural_world(int(seed))
    try:
        return WORLDS[name]()
    except KeyError:
        raise ValueError(
            f"unknown world {name!r}; built-in worlds: {', '.join(sorted(WORLDS))}, procedural:SEED, "
            "procedural-floor:SEED[:WxH], or a folder holding mesh.ply (and objects.json)"
        ) from None


PEOPLE_SUFFIX = "+people="


def with_people(world: World, count_text: str) -> World:
    """The world with `count_text` people walking through it (seeded by the world's name)."""
    import dataclasses
    import zlib

    from liftnav_tools.sim.people import plan_walkers

    if not count_text.isdigit() or not 1 <= int(count_text) <= 20:
        raise ValueError(f"people are asked for as NAME{PEOPLE_SUFFIX}N with N from 1 to 20, not "
                         f"{world.name}{PEOPLE_SUFFIX}{count_text}")  # fmt: skip
    first_id = max(o.id for o in world.objects) + 1
    walkers = plan_walkers(world, int(count_text), seed=zlib.crc32(world.name.encode()), first_id=first_id)
    return dataclasses.replace(world, name=f"{world.name}{PEOPLE_SUFFIX}{count_text}", people=walkers)
