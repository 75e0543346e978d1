"""No plan is made on a map about to move: real mapper and planner processes, the demo played
with poses drifting 5 % and its loop closures' corrections (`liftnav play`'s drift). When the
mapper starts fusing its map again it says so (MapMoving on `<robot>/map/moving`, naming the
version it serves); a plan asked at that moment is answered on the moved map, a newer version
(without the hold it is answered at once on the old one, whose walls the correction moves)."""

import threading

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import BusCounters, subscribe
from liftnav.messages import MapMoving, PlanReply, PlanRequest
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.sim.pose_drift import DriftParams
from tests.stack_fixture import running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def _planner_heard(session, from_version: int) -> bool:
    """The planner's status names the map moving, or it holds the moved one already."""
    planner = statuses(session)["planner"]
    return planner["maps_moving"].get(ROBOT) == from_version or planner["maps"].get(ROBOT, -1) > from_version


def test_a_plan_asked_while_the_map_moves_is_made_on_the_moved_map(tmp_path, demo_dataset):
    dataset = open_dataset(demo_dataset)
    start, goal = (np.asarray(dataset[i].world_from_camera)[:3, 3] for i in (0, 30))  # where the camera flew
    answered, lock = [], threading.Lock()

    with running_stack(tmp_path, ("mapper", "planner"), robot_id=ROBOT, service_env=world_service_env("demo")) as stack:
        session = stack.session

        def ask(notice: MapMoving) -> None:
            # the planner heard the notice too (its own path from the mapper may be slower than ours)
            until(lambda: _planner_heard(session, notice.from_version), 10, "the planner hearing the notice")
            request = PlanRequest(robot_id=ROBOT, request_id=f"moving-{notice.from_version}",
                                  start_world_m=tuple(start), goal_world_m=tuple(goal), timeout_s=30.0)  # fmt: skip
            replies = list(session.get(keys.plan(ROBOT), payload=request.encode(), timeout=30.0))
            with lock:
                answered.append((notice.from_version, PlanReply.decode(replies[0].ok.payload.to_bytes())))

        def on_moving(_key, notice: MapMoving) -> None:  # at once, on a thread of its own: the moment it moves
            threading.Thread(target=ask, args=(notice,), daemon=True).start()

        subscriber = subscribe(session, keys.map_moving(ROBOT), MapMoving, on_moving, BusCounters())
        try:
            play(session, dataset, robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True, show_progress=False,
                 drift=DriftParams(percent=5.0, seed=0))  # fmt: skip
            until(lambda: len(answered) == 2, 60, "a plan answered for each of the two loop closures")
        finally:
            subscriber.undeclare()
        planner_log = stack.log_tail("planner", lines=40)
    for from_version, reply in answered:
        assert reply.map_version > from_version, (from_version, reply.map_version, reply.reason, reply.message)
    assert "has not come" not in planner_log
