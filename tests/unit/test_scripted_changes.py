"""Worlds whose room changes as they run (`NAME+changes`, liftnav_tools/sim/scripted_changes.py),
and the ground-truth monitor of a robot among people."""

import numpy as np
import pytest

from liftnav_tools.sim.collision_monitor import CollisionMonitor, person_distance_m
from liftnav_tools.sim.export import changes_record
from liftnav_tools.sim.people import Walker
from liftnav_tools.sim.scripted_changes import MOVE_M, with_changes, world_at
from liftnav_tools.sim.world import World, room_structure
from liftnav_tools.sim.worlds import build_world


@pytest.mark.parametrize("name", ["demo+changes", "procedural:3+people=2+changes"])
def test_a_changes_world_moves_one_object_1_m_onto_clear_floor_and_takes_another_away(name):
    world = build_world(name)
    record = changes_record(world, world.camera_frames)
    assert [c["kind"] for c in record] == ["moved", "removed"]
    moved, removed = record
    assert moved["object_id"] != removed["object_id"] and removed["aabb_after"] is None
    before, after = (np.asarray(moved[k]) for k in ("aabb_before", "aabb_after"))
    assert np.linalg.norm(after[0] - before[0]) == pytest.approx(MOVE_M, abs=1e-3) and after[0][2] == before[0][2]
    end = world_at(world, world.camera_frames, world.camera_frames)
    assert removed["object_id"] not in end.labels()
    for other in end.furniture():  # the new place is clear of everything else
        if other.id != moved["object_id"]:
            lo, hi = other.aabb()
            assert np.any(after[0][:2] >= hi[:2]) or np.any(after[1][:2] <= lo[:2]), other.label
    first = world_at(world, 0, world.camera_frames)
    assert {o.id for o in first.objects} == {o.id for o in build_world(name.removesuffix("+changes")).objects}


def test_a_world_without_furniture_to_change_says_so():
    room = World("empty", (4.0, 4.0, 2.5), room_structure((4.0, 4.0, 2.5)), camera_stations=[(2.0, 2.0, 0.8)])
    with pytest.raises(ValueError, match=r"empty has 0 pieces of furniture: \+changes needs two to change"):
        with_changes(room)


def test_the_monitor_counts_a_person_the_body_came_within_its_radius_of_where_they_were_then():
    walker = Walker(id=50, start_xy_m=(0.0, 0.0), end_xy_m=(4.0, 0.0), speed_m_s=1.0, stand_s=1.0)
    assert person_distance_m(np.array([2.0, 1.0, 1.0]), [walker], 2.0, 0.0) == pytest.approx(1.0 - walker.radius_m)
    assert person_distance_m(np.array([2.0, 0.0, walker.height_m + 0.5]), [walker], 2.0, 0.0) == pytest.approx(0.5)
    monitor = CollisionMonitor(surface=lambda points: np.full(len(points), 5.0), radius_m=0.1, people=[walker])
    monitor.observe(np.array([2.0, 0.2, 1.0]), 0.0)  # the person is at x = 0 then: 2 m away
    assert monitor.summary()["person_collisions"] == 0
    monitor.observe(np.array([2.0, 0.2, 1.0]), 2.0)  # now at x = 2: 0.2 m from their axis
    assert monitor.summary()["person_collisions"] == 1 and monitor.summary()["person_closest_approach_m"] < 0.1
