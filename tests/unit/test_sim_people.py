"""People in the simulated worlds (liftnav_tools/sim/people.py): `NAME+people=N`, their walks,
and the renderer drawing each one, labelled `person`, where the time puts them."""

import numpy as np
import pytest

from liftnav.geometry import look_at
from liftnav_tools.sim.people import PERSON_LABEL, STAND_S, WALK_SPEED_M_S, walkable_floor
from liftnav_tools.sim.render import Renderer, default_intrinsics
from liftnav_tools.sim.worlds import build_world


def test_people_are_asked_for_after_a_worlds_name_and_drawn_from_its_name():
    world = build_world("procedural:3+people=2")
    assert world.name == "procedural:3+people=2" and len(world.people) == 2
    assert {world.labels()[w.id] for w in world.people} == {PERSON_LABEL}
    assert not {w.id for w in world.people} & {o.id for o in world.objects}
    again = build_world("procedural:3+people=2")
    assert again.people == world.people and again.fingerprint() == world.fingerprint()
    assert build_world("procedural:3").fingerprint() != world.fingerprint()
    for bad in ("demo+people=0", "demo+people=two", "demo+people=21"):
        with pytest.raises(ValueError, match=r"people are asked for as NAME\+people=N"):
            build_world(bad)


def test_a_person_walks_back_and_forth_at_a_walkers_pace_and_stands_at_each_end():
    walker = build_world("demo+people=1").people[0]
    walk_s = walker.length_m / WALK_SPEED_M_S
    start = walker.position_at(-walker.phase_s)  # the walk's own time 0
    np.testing.assert_allclose(start, walker.start_xy_m)
    step = walker.position_at(-walker.phase_s + 1.0) - start
    assert np.hypot(*step) == pytest.approx(WALK_SPEED_M_S, rel=1e-6)
    at_end = [walker.position_at(-walker.phase_s + walk_s + t) for t in (0.1, STAND_S - 0.1)]
    np.testing.assert_allclose(at_end, [walker.end_xy_m] * 2)
    np.testing.assert_allclose(walker.position_at(-walker.phase_s + 2 * (walk_s + STAND_S)), start, atol=1e-9)


@pytest.mark.parametrize("name", ["demo+people=2", "procedural:7+people=3", "two_rooms+people=2"])
def test_walks_cross_free_floor_in_a_cameras_view_and_keep_out_of_its_orbit(name):
    world = build_world(name)
    free, origin = walkable_floor(world, 0.22)
    for walker in world.people:
        line = np.linspace(walker.start_xy_m, walker.end_xy_m, 50)
        cells = np.floor((line - origin) / 0.1).astype(int)
        assert free[cells[:, 0], cells[:, 1]].all(), walker
        for x, y, orbit_m in world.camera_stations:
            assert np.min(np.hypot(line[:, 0] - x, line[:, 1] - y)) >= orbit_m + walker.radius_m + 0.55


def test_the_renderer_draws_a_person_where_the_time_puts_them_in_front_of_the_wall():
    world = build_world("demo+people=1")
    walker = world.people[0]
    intrinsics = default_intrinsics()
    for time_s in (0.0, 3.0):
        x, y = walker.position_at(time_s)
        eye = np.array([x - 2.0, y, 1.2]) if x > 2.5 else np.array([x + 2.0, y, 1.2])
        frame = Renderer(world).render(look_at(eye, [x, y, 1.2]), intrinsics, time_s=time_s)
        person = frame.instance == walker.id
        assert person[intrinsics.height_px // 2, intrinsics.width_px // 2], time_s  # in the middle of the view
        assert np.median(frame.depth_m[person]) == pytest.approx(2.0 - walker.radius_m, abs=0.05)
    empty = build_world("demo")
    unchanged = Renderer(empty).render(look_at(eye, [x, y, 1.2]), intrinsics)
    assert not np.isin(unchanged.instance, [walker.id]).any()
