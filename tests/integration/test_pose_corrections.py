"""Real mapper, detector and lifter processes follow a SLAM system's corrections: the demo played
with poses that drift 5 % of the distance (`liftnav play`'s drift, liftnav_tools/sim/
pose_drift.py), and its two loop closures' corrections on `<robot>/pose/corrections`. The mapper
fuses its map again from its keyframes each time and publishes it whole with a new version; the
map it serves then lies on the room's surfaces (0.867 of its occupied cells ignoring the
corrections, tests/unit/test_refusion.py). The lifter moves the observations of the frames
corrected, and its objects with them. Corrections that name no frame change nothing and say so."""

import json
import threading

import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import BusCounters, subscribe
from liftnav.messages import MapSlices, ObjectList, PoseCorrection, PoseCorrections
from liftnav_tools.datasets import open_dataset
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.sim.pose_drift import DriftParams
from tests.integration.test_mapper_process import full_map
from tests.stack_fixture import running_stack, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"


def _status(session, service: str = "mapper") -> dict:
    replies = [r.ok for r in session.get(keys.status(service, "*"), timeout=3.0) if r.ok is not None]
    assert len(replies) == 1
    return json.loads(replies[0].payload.to_bytes())


def test_the_mapper_fuses_its_map_again_at_corrected_poses_and_publishes_it_whole(tmp_path, demo_dataset, demo_world):
    dataset = open_dataset(demo_dataset)
    published, lock = [], threading.Lock()

    def on_slices(_key, message: MapSlices) -> None:
        with lock:
            published.append((message.map_version, message.full))

    services = ("mapper", "detector", "lifter")
    with running_stack(tmp_path, services, robot_id=ROBOT, service_env=world_service_env("demo")) as stack:
        subscriber = subscribe(stack.session, keys.map_slices(ROBOT), MapSlices, on_slices, BusCounters())
        try:
            play(stack.session, dataset, robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True, show_progress=False,
                 drift=DriftParams(percent=5.0, seed=0))  # fmt: skip
            corrected = until(lambda: (s := _status(stack.session))["pose_corrections"]["applied"] == 2 and s, 30,
                              "two corrections applied")  # fmt: skip
            lifter = until(lambda: (s := _status(stack.session, "lifter"))["pose_corrections"]["applied"] == 2 and s,
                           30, "the lifter following both")  # fmt: skip
            objects = ObjectList.decode(next(r.ok for r in stack.session.get(keys.objects(ROBOT), timeout=5.0)
                                             if r.ok is not None).payload.to_bytes()).objects  # fmt: skip
            robot_map = full_map(stack.session)
            nothing = PoseCorrections(robot_id=ROBOT, stamp_ns=1, corrections=[
                PoseCorrection(frame_id=99_999, stamp_ns=1, world_from_camera=np.eye(4).tolist())])  # fmt: skip
            stack.session.put(keys.pose_corrections(ROBOT), nothing.encode())
            until(lambda: _status(stack.session)["pose_corrections"]["received"] == 3, 10, "the third correction")
            until(lambda: _status(stack.session, "lifter")["pose_corrections"]["received"] == 3, 10, "the lifter's")
            after = _status(stack.session)
            stack.check_alive()
        finally:
            subscriber.undeclare()
    assert after["pose_corrections"]["applied"] == 2  # the third named no keyframe: nothing fused again
    assert corrected["pose_corrections"]["keyframes_moved"] >= 20 and corrected["keyframes"] >= 20
    assert "named 0 keyframes kept and moved none" in stack.log_tail("mapper", lines=40)
    assert "name none this lifter lifted" in stack.log_tail("lifter", lines=40)
    assert lifter["pose_corrections"]["observations_moved"] >= 50
    truth = demo_world.ground_truth()
    errors_m = [min(float(np.linalg.norm(np.subtract(o.centroid_world_m, t["centroid"]))) for t in truth
                    if t["label"] == o.label) for o in objects]  # fmt: skip
    # the demo's own median with true poses is 0.09-0.16 m (bench drift: its table's extent flips)
    assert len(objects) >= 6 and np.median(errors_m) <= 0.2, sorted(zip(errors_m, (o.label for o in objects)))
    versions = [v for v, _ in published]
    assert versions == sorted(versions) and sum(full for _, full in published) >= 3  # the first map, and each swap
    vertices, triangles, _ = demo_world.mesh_arrays()
    occupied = np.argwhere(robot_map.states == MapSlices.OCCUPIED)
    centres = robot_map.origin_world_m + (occupied + 0.5) * robot_map.cell_size_m
    on_surface = float(np.mean(SurfaceDistance(vertices, triangles)(centres) <= 0.05))
    assert on_surface >= 0.95, on_surface
