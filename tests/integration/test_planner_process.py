"""The planner as a real process over Zenoh: maps from slices and from a late-joiner query,
trajectories or reason codes as replies."""

import time

import numpy as np
import pytest

from liftnav import keys
from liftnav.distance_field import distance_to_obstacles_m
from liftnav.messages import (
    ArrayBlob,
    MapSlices,
    ObjectList,
    PeopleSeen,
    PersonSeen,
    PlanReply,
    PlanRequest,
    TrajectoryCheck,
    TrajectoryCheckReply,
)
from tests.conftest import box_room_states, pillar_object
from tests.stack_fixture import planner_holds, running_stack, until

pytestmark = pytest.mark.integration


def full_map(robot_id: str) -> MapSlices:
    states = box_room_states()
    obstacle = states == MapSlices.OCCUPIED
    distance_mm = np.round(distance_to_obstacles_m(obstacle, 0.05, 2.0) * 1000).astype(np.uint16)
    return MapSlices(
        robot_id=robot_id,
        map_version=7,
        stamp_ns=time.time_ns(),
        origin_world_m=(0, 0, 0),
        cell_size_m=0.05,
        shape_xyz=states.shape,
        full=True,
        z_indices=list(range(states.shape[2])),
        slices=ArrayBlob.from_array(np.moveaxis(states, 2, 0), compress=True),
        distance_mm=ArrayBlob.from_array(np.moveaxis(distance_mm, 2, 0), compress=True),
        max_distance_m=2.0,
        unknown_is_occupied=True,
    )


def ask(session, robot_id: str, payload: bytes) -> PlanReply:
    replies = [r for r in session.get(keys.plan(robot_id), payload=payload, timeout=10.0)]
    assert len(replies) == 1 and replies[0].ok is not None
    return PlanReply.decode(replies[0].ok.payload.to_bytes())


def request(robot_id: str, **kwargs) -> bytes:
    fields = dict(robot_id=robot_id, request_id="q1", start_world_m=(0.5, 1.25, 0.75), goal_world_m=(2.5, 1.25, 0.75))
    return PlanRequest(**(fields | kwargs)).encode()


def test_planner_plans_on_published_and_queried_maps_and_answers_failures_as_data(tmp_path):
    with running_stack(tmp_path, ("planner",)) as stack:
        session = stack.session
        # robotq's "mapper" only answers queries: the planner must fetch the map itself.
        late = session.declare_queryable(
            keys.map_slices("robotq"),
            lambda q: (q.reply(keys.map_slices("robotq"), full_map("robotq").encode()), q.drop()),
        )
        # a query before the planner's session knows of the new queryable rightly finds no map:
        # asked again until its answer comes from the fetched map
        reply = until(lambda: (r := ask(session, "robotq", request("robotq"))).reason != "no_map" and r, 10,
                      "a plan on robotq's fetched map")  # fmt: skip
        assert reply.ok, reply.message
        assert reply.planner == "fast" and reply.map_version == 7
        points = reply.points_world_m.to_array()
        np.testing.assert_allclose(points[0], [0.5, 1.25, 0.75])
        np.testing.assert_allclose(points[-1], [2.5, 1.25, 0.75])
        assert len(reply.times_s.to_array()) == len(points)

        # robotp's map arrives as a publication.
        session.put(keys.map_slices("robotp"), full_map("robotp").encode())
        until(lambda: planner_holds(session, "robotp"), 10, "the planner holding robotp's published map")
        assert ask(session, "robotp", request("robotp")).ok

        no_map = ask(session, "nobody", request("nobody"))
        assert (no_map.ok, no_map.reason) == (False, "no_map")
        assert "nobody" in no_map.message
        garbage = ask(session, "robotp", b"\x00garbage")
        assert (garbage.ok, garbage.reason) == (False, "invalid_request")
        outside = ask(session, "robotp", request("robotp", start_world_m=(30.0, 30.0, 30.0)))
        assert (outside.ok, outside.reason, outside.nav2_error_code) == (False, "start_outside_map", 203)
        blocked = ask(session, "robotp", request("robotp", start_world_m=(1.2, 1.25, 0.75)))  # touching the pillar
        assert (blocked.ok, blocked.reason, blocked.nav2_error_code) == (False, "start_blocked", 205)
        assert ask(session, "robotp", request("robotp")).ok  # still serving after bad input
        late.undeclare()
        stack.check_alive()


def test_planner_resolves_object_ids_from_the_registry_and_stops_at_the_approach_point(tmp_path):
    pillar = pillar_object(id=4, label="refrigerator")
    with running_stack(tmp_path, ("planner",)) as stack:
        session = stack.session
        session.put(keys.map_slices("robotp"), full_map("robotp").encode())
        session.put(keys.objects("robotp"), ObjectList(robot_id="robotp", version=1, objects=[pillar]).encode())
        until(lambda: planner_holds(session, "robotp", objects=1), 10, "the planner holding robotp's map and registry")
        reply = ask(session, "robotp", request("robotp", goal_world_m=None, goal_object_id=4))
        assert reply.ok, reply.message
        end = reply.points_world_m.to_array()[-1]
        assert end[0] < 1.25 and abs(end[1] - 1.25) <= 0.05  # in front of the pillar, on the robot's side
        np.testing.assert_allclose(reply.goal_world_m, end)
        unknown = ask(session, "robotp", request("robotp", goal_world_m=None, goal_object_id=99))
        assert (unknown.ok, unknown.reason) == (False, "unknown_object")
        assert "99" in unknown.message and "[4]" in unknown.message
        stack.check_alive()


def test_a_full_planner_answers_busy_at_once_and_loses_no_query(tmp_path):
    with running_stack(tmp_path, ("planner",), service_env={"planner": {"PLANNER_MAX_QUEUED_QUERIES": "1"}}) as stack:
        session = stack.session
        session.put(keys.map_slices("robotb"), full_map("robotb").encode())
        until(lambda: planner_holds(session, "robotb"), 10, "the planner holding robotb's map")
        pending = [
            session.get(keys.plan("robotb"), payload=request("robotb", request_id=f"q{i}"), timeout=20.0)
            for i in range(24)
        ]  # all sent before any is answered
        replies = [[PlanReply.decode(r.ok.payload.to_bytes()) for r in handler] for handler in pending]
        stack.check_alive()
    assert all(len(r) == 1 for r in replies), "every query gets exactly one reply"
    reasons = [r[0].reason if not r[0].ok else "ok" for r in replies]
    assert set(reasons) == {"ok", "busy"}, reasons
    busy = next(r[0] for r in replies if r[0].reason == "busy")
    assert busy.request_id.startswith("q") and "try again" in busy.message


def test_an_exception_inside_planning_is_answered_internal_error_at_once(monkeypatch):
    """The planner's wiring in this process over a real bus, planning made to raise: the caller
    gets `internal_error` with a sentence, not silence until its timeout, and the next query is
    served."""
    import threading

    from liftnav.bus import ZenohSettings, open_session
    from liftnav_tools.stack import free_tcp_ports
    from services.planner import replies
    from services.planner.service import PlannerService
    from services.planner.settings import PlannerSettings

    endpoint = f"tcp/127.0.0.1:{free_tcp_ports(1)[0]}"
    planner_session = open_session(ZenohSettings(listen=[endpoint]))
    client = open_session(ZenohSettings(connect=[endpoint]))
    stop = threading.Event()
    service = PlannerService(PlannerSettings(zenoh=ZenohSettings(listen=[endpoint])), planner_session)
    runner = threading.Thread(target=service.run, args=(stop,))
    try:
        runner.start()
        deadline = time.monotonic() + 60
        while service.maps.get("roboti") is None and time.monotonic() < deadline:
            client.put(keys.map_slices("roboti"), full_map("roboti").encode())  # until the planner is subscribed
            time.sleep(0.2)
        assert service.maps.get("roboti") is not None, "the planner never received the map"

        def broken(*_args, **_kwargs):
            raise RuntimeError("a bug inside planning")

        monkeypatch.setattr(replies, "plan_path", broken)
        failed = ask(client, "roboti", request("roboti"))  # ask() asserts exactly one reply arrived
        assert (failed.ok, failed.reason, failed.nav2_error_code) == (False, "internal_error", 200)
        assert "a bug inside planning" in failed.message and failed.request_id == "q1"
        monkeypatch.undo()
        served = ask(client, "roboti", request("roboti"))
        assert served.ok and served.verified and served.min_clearance_m >= 0.1 and served.nav2_error_code == 0
    finally:
        stop.set()
        runner.join(timeout=30)
        client.close()
        planner_session.close()


def test_planner_shards_each_serve_their_own_robots_and_a_query_gets_one_answer(tmp_path):
    """Three robots dealt to two planners (robot1 and robot3 to the first, robot2 to the second):
    each plans on its own robots' maps only, and a plan query is answered once, by its shard."""
    robots = {robot: {} for robot in ("robot1", "robot2", "robot3")}
    with running_stack(tmp_path, ("planner",), robots=robots, planner_shards=2) as stack:
        session = stack.session
        assert sorted(stack.processes) == ["planner#1", "planner#2"]
        publishers = {robot: session.declare_publisher(keys.map_slices(robot)) for robot in robots}
        for robot, publisher in publishers.items():
            publisher.put(full_map(robot).encode())
        until(lambda: all(planner_holds_in_shards(session, robot) for robot in robots), 10, "every robot's map held")
        served = shard_maps(session)
        assert served == {"robot1,robot3": ["robot1", "robot3"], "robot2": ["robot2"]}
        for robot in robots:
            reply = ask(session, robot, request(robot))  # one reply, asserted in ask()
            assert reply.ok, reply.message
        for publisher in publishers.values():
            publisher.undeclare()
        stack.check_alive()


def shard_maps(session) -> dict[str, list[str]]:
    """{a planner's PLANNER_ROBOTS: the robots whose maps it holds}, from every planner's status."""
    import json

    replies = [r.ok for r in session.get(keys.status("planner", "*"), timeout=3.0) if r.ok is not None]
    statuses = [json.loads(r.payload.to_bytes()) for r in replies]
    return {s["robot_id"]: sorted(s["maps"]) for s in statuses}


def planner_holds_in_shards(session, robot_id: str) -> bool:
    return any(robot_id in held for held in shard_maps(session).values())


def test_a_person_seen_is_an_obstacle_until_a_second_after_they_were_last_seen(tmp_path):
    """The mapper keeps people out of its map and says where they stand (PeopleSeen): a goal where
    a person stands is blocked, a trajectory through them fails its check; a second after the last
    word of them both are free again."""
    goal = (2.5, 0.5, 0.75)  # free floor beside the pillar
    through = ArrayBlob.from_array(np.array([[2.0, 0.5, 0.75], [2.5, 0.5, 0.75], [2.8, 0.5, 0.75]]))
    with running_stack(tmp_path, ("planner",)) as stack:
        session = stack.session
        session.put(keys.map_slices("robotp"), full_map("robotp").encode())
        until(lambda: planner_holds(session, "robotp"), 10, "the planner holding robotp's map")
        assert ask(session, "robotp", request("robotp", goal_world_m=goal)).ok
        now_ns = time.time_ns()
        person = PersonSeen(centre_world_m=goal[:2], radius_m=0.2, z_range_m=(0.0, 1.5), stamp_ns=now_ns)
        session.put(keys.people("robotp"), PeopleSeen(robot_id="robotp", stamp_ns=now_ns, people=[person]).encode())
        blocked = until(lambda: (r := ask(session, "robotp", request("robotp", goal_world_m=goal))).reason and r, 5,
                        "the goal refused while a person stands there")  # fmt: skip
        # refused as blocked: a goal closer than the robot radius to what is burned in (before issue 37's
        # join check, the A* seed to the nearest free cell failed verification as unsafe_trajectory)
        assert not blocked.ok and blocked.reason == "goal_blocked", blocked
        check = TrajectoryCheck(robot_id="robotp", request_id="c1", points_world_m=through)
        (answer,) = [r.ok for r in session.get(keys.plan_check("robotp"), payload=check.encode(), timeout=5)]
        assert TrajectoryCheckReply.decode(answer.payload.to_bytes()).keeps_radius is False
        # not seen again: gone from the grid a second after
        free = until(lambda: (r := ask(session, "robotp", request("robotp", goal_world_m=goal))).ok and r, 5,
                     "the goal free again a second after the person was last seen")  # fmt: skip
        assert free.ok
        # a person come up beside the robot (their reach, widened by a walk, over its start): the
        # robot still plans away from where it stands, and the trajectory ahead stays clear of them
        start = (0.5, 1.25, 0.75)
        now_ns = time.time_ns()
        beside = PersonSeen(centre_world_m=(0.5, 1.6), radius_m=0.2, z_range_m=(0.0, 1.5),
                            stamp_ns=now_ns - 200_000_000)  # fmt: skip
        session.put(keys.people("robotp"), PeopleSeen(robot_id="robotp", stamp_ns=now_ns, people=[beside]).encode())
        to_them = request("robotp", start_world_m=(2.5, 1.25, 0.75), goal_world_m=(0.5, 1.6, 0.75))
        until(lambda: not ask(session, "robotp", to_them).ok, 5, "the planner holding the person beside the robot")
        away = ask(session, "robotp", request("robotp", start_world_m=start, goal_world_m=(2.5, 1.0, 0.75)))
        assert away.ok, away  # start_blocked, before: the robot was inside their reach
        path = away.points_world_m.to_array()
        assert np.min(np.hypot(path[:, 0] - 0.5, path[:, 1] - 1.6)) >= 0.3  # their radius and the robot's
        stack.check_alive()
