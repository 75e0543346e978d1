"""The built-in and procedural worlds: Replica-like sizes and clutter, the layouts the planner
benchmark needs (a doorway, blocked straight lines, flush and deep objects), determinism."""

import numpy as np
import pytest

from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.worlds import WORLDS, build_world

NAMES = [*WORLDS, "procedural:0", "procedural:1", "procedural:7", "procedural:123456"]


def _overlap_volume_m3(a, b) -> float:
    (la, ha), (lb, hb) = a.aabb(), b.aabb()
    return float(np.prod(np.clip(np.minimum(ha, hb) - np.maximum(la, lb), 0.0, None)))


@pytest.mark.parametrize("name", NAMES)
def test_world_is_replica_like_and_its_furniture_does_not_interpenetrate(name):
    world = build_world(name)
    sx, sy, sz = world.size_m
    assert 5.0 <= max(sx, sy) <= 10.0 and 4.0 <= min(sx, sy) <= 8.0 and 2.5 <= sz <= 3.0
    furniture = world.furniture()
    assert 8 <= len(furniture) <= (30 if name in ("banquet", "lecture") else 20)  # the crowded ones: rows of chairs
    for i, a in enumerate(furniture):
        lo, hi = a.aabb()
        assert np.all(lo >= -1e-9) and np.all(hi <= np.asarray(world.size_m) + 1e-9), a.label
        for b in furniture[i + 1 :]:
            if {a.label, b.label} != {"laptop", "dining table"} and "microwave" not in (a.label, b.label):
                assert _overlap_volume_m3(a, b) < 1e-6, (a.label, b.label)
    for x, y, radius in world.camera_stations:
        assert radius < x < sx - radius and radius < y < sy - radius


def test_procedural_worlds_are_deterministic_and_differ_by_seed():
    assert build_world("procedural:5").fingerprint() == build_world("procedural:5").fingerprint()
    assert build_world("procedural:5").fingerprint() != build_world("procedural:6").fingerprint()
    with pytest.raises(ValueError, match="procedural:SEED"):
        build_world("procedural:abc")


def _clearance_along(surface, a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(surface(a + np.linspace(0, 1, 400)[:, None] * (b - a)).min())


def test_two_rooms_are_joined_by_a_doorway_only():
    world = build_world("two_rooms")
    surface = SurfaceDistance(*world.mesh_arrays()[:2])
    assert _clearance_along(surface, [3.5, 2.5, 1.0], [5.5, 2.5, 1.0]) > 0.3  # through the doorway
    assert _clearance_along(surface, [3.5, 1.0, 1.0], [5.5, 1.0, 1.0]) < 0.01  # through the wall
    assert _clearance_along(surface, [3.5, 2.5, 2.4], [5.5, 2.5, 2.4]) < 0.01  # through the lintel


def test_most_straight_lines_in_the_maze_are_blocked():
    world = build_world("maze")
    surface = SurfaceDistance(*world.mesh_arrays()[:2])
    rng = np.random.default_rng(0)
    points = np.column_stack([rng.uniform(0.3, 7.7, (60, 2)), np.full(60, 1.2)])
    blocked = [_clearance_along(surface, a, b) < 0.1 for a, b in zip(points[::2], points[1::2])]
    assert np.mean(blocked) > 0.5


def test_worlds_have_flush_wall_objects_and_large_objects_whose_centre_is_no_goal():
    world = build_world("bedroom")
    surface = SurfaceDistance(*world.mesh_arrays()[:2])
    tv = next(o for o in world.furniture() if o.label == "tv")
    lo, hi = tv.aabb()
    assert world.size_m[0] - hi[0] == pytest.approx(0.04)  # 4 cm off the wall
    for label in ("bed", "couch"):
        obj = next(o for o in world.furniture() if o.label == label)
        centre = np.mean(obj.aabb(), axis=0)
        # Its centre lies within the robot's radius of the surface (or inside): the semantic trap.
        assert surface(centre[None])[0] < 0.1, label


@pytest.mark.parametrize("name", ["procedural-floor:0", "procedural-floor:3", "procedural-floor:1:20x15"])
def test_a_procedural_floor_is_rooms_off_corridors_every_one_reachable_through_its_doorway(name):
    """Every camera station (one or two per room, more along the corridors) lies in the one
    connected free space that a 0.2 m robot with its 1.5 r margin can use at camera height: each room
    opens through its doorway, and the corridors join; the furniture keeps off itself and the walls."""
    from scipy import ndimage

    world = build_world(name)
    sx, sy, sz = world.size_m
    assert 20.0 <= sx <= 40.0 and 15.0 <= sy <= 30.0 and sz == pytest.approx(2.8)
    assert world.camera_frames == 90 * len(world.camera_stations) and len(world.camera_stations) >= 12
    furniture = world.furniture()
    for i, a in enumerate(furniture):
        lo, hi = a.aabb()
        assert np.all(lo >= -1e-9) and np.all(hi <= np.asarray(world.size_m) + 1e-9), a.label
        for b in furniture[i + 1 :]:
            if {a.label, b.label} != {"laptop", "dining table"}:
                assert _overlap_volume_m3(a, b) < 1e-6, (a.label, b.label)
    surface = SurfaceDistance(*world.mesh_arrays()[:2])
    cell_m = 0.1
    xs, ys = np.arange(0.05, sx, cell_m), np.arange(0.05, sy, cell_m)
    grid_x, grid_y = np.meshgrid(xs, ys, indexing="ij")
    points = np.column_stack([grid_x.ravel(), grid_y.ravel(), np.full(grid_x.size, world.camera_height_m)])
    free = (surface(points) > 0.3).reshape(grid_x.shape)
    components, _ = ndimage.label(free)
    at_stations = {int(components[int(x / cell_m), int(y / cell_m)]) for x, y, _ in world.camera_stations}
    assert len(at_stations) == 1 and 0 not in at_stations
    assert _clearance_along(surface, [0.5, 0.5, 1.0], [sx - 0.5, sy - 0.5, 1.0]) < 0.01  # walls between


def test_procedural_floors_are_deterministic_and_named_like_procedural_worlds():
    assert build_world("procedural-floor:4").fingerprint() == build_world("procedural-floor:4").fingerprint()
    assert build_world("procedural-floor:4").fingerprint() != build_world("procedural-floor:5").fingerprint()
    assert build_world("procedural-floor:2:30x20").size_m[:2] == (30.0, 20.0)
    assert build_world("procedural-floor:2:30x20").name == "procedural-floor:2:30x20"
    for bad in ("procedural-floor:x", "procedural-floor:1:30", "procedural-floor:1:5x5"):
        with pytest.raises(ValueError, match="procedural-floor:SEED|20-40 m"):
            build_world(bad)
