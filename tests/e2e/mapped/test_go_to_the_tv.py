"""The whole stack on the demo world (the folder's mapped stack): "go to the tv" through REST,
judged against the GT mesh; user mistakes are 4xx with a sentence. (A dead planner's 503 is
tests/e2e/test_faults.py's: killing it here would take the shared stack's planner away.)"""

import json

import numpy as np
import pytest

from liftnav.polyline import path_length_m, resample
from liftnav.robot_description import RobotDescription
from liftnav_tools.evaluation import SurfaceDistance, rest_to_rest_bound_s
from liftnav_tools.sim.world import World
from tests.stack_fixture import go_to_the

pytestmark = [pytest.mark.e2e, pytest.mark.xdist_group("mapped")]  # one worker holds the mapped stack
ROBOT = "robot1"
ROBOT_RADIUS_M = RobotDescription().radius_m  # the stack runs with the default description


def object_distance(world: World, label: str) -> SurfaceDistance:
    parts = next(o for o in world.furniture() if o.label == label).parts
    offsets = np.cumsum([0] + [len(p.vertices) for p in parts[:-1]])
    return SurfaceDistance(
        np.concatenate([p.vertices for p in parts]), np.concatenate([p.triangles + o for p, o in zip(parts, offsets)])
    )


def test_go_to_the_tv(mapped, demo_dataset, demo_world):
    with mapped.stack.client(timeout=30.0) as client:
        goal = go_to_the(client, "tv", robot_id=ROBOT)
        assert goal["status"] == "handed_over", goal
        assert client.get(f"/v1/robots/{ROBOT}/goals/{goal['goal_id']}").json()["status"] == "handed_over"

        # The REST contract: user mistakes are 4xx with a sentence, never 500.
        never_seen = client.post(f"/v1/robots/{ROBOT}/goals", json={"object_id": 999})
        assert never_seen.status_code == 404
        assert "999" in never_seen.json()["detail"] and "tv" in never_seen.json()["detail"]
        # a class not seen is explored for (this played-back robot flies nothing: canceled here)
        unseen = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the bed"})
        assert unseen.status_code == 201 and unseen.json()["target"]["label"] == "bed", unseen.text
        if unseen.json()["status"] == "exploring":
            assert client.post(f"/v1/robots/{ROBOT}/goals/{unseen.json()['goal_id']}/cancel").status_code == 200
        else:
            assert unseen.json()["reason"] == "not_found", unseen.json()
        assert client.post(f"/v1/robots/{ROBOT}/goals", json={"query": ""}).status_code == 422
        assert client.post(f"/v1/robots/{ROBOT}/goals", json={"nonsense": 1}).status_code == 422
        assert client.post(f"/v1/robots/{ROBOT}/goals", content=b"{not json").status_code == 422
        assert client.post("/v1/robots/robot9/goals", json={"query": "tv"}).status_code == 404
        far = client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [100.0, 100.0, 100.0]})
        assert far.status_code == 422 and "outside the map" in far.json()["detail"]
        assert client.post(f"/v1/robots/{ROBOT}/goals", json={"position": [1.0, "NaN", 1.0]}).status_code == 422
        objects = client.get(f"/v1/robots/{ROBOT}/objects").json()
        tvs = client.get(f"/v1/robots/{ROBOT}/objects", params={"label": "tv"}).json()
        assert [o["label"] for o in tvs] == ["tv"]
        near_tv = client.get(f"/v1/robots/{ROBOT}/objects", params={"near": "3.0,4.9,1.3", "radius_m": 0.6})
        assert [o["label"] for o in near_tv.json()] == ["tv"]
        bad = client.get(f"/v1/robots/{ROBOT}/objects", params={"near": "3.0,north"})
        assert bad.status_code == 422 and "three finite numbers" in bad.json()["detail"]
        assert {"id", "label", "centroid", "aabb_min", "aabb_max", "observations"} <= set(objects[0])

        assert client.get("/healthz").status_code == 200

    assert goal["target"]["label"] == "tv" and goal["planner"] == "fast"  # the spline, not the A* fallback
    assert goal["verified"] and goal["min_clearance_m"] >= ROBOT_RADIUS_M and goal["nav2_error_code"] == 0
    points = np.array(goal["trajectory"]["points"])
    # From where the robot stands (inside the camera's unseen surroundings) the path stays direct and
    # is flown near the fastest the limits allow for its length.
    straight_m = float(np.linalg.norm(points[-1] - points[0]))
    assert path_length_m(points) <= 1.2 * straight_m
    robot = RobotDescription()
    bound_s = rest_to_rest_bound_s(path_length_m(points), v_max_mps=robot.v_max_mps, a_max_mps2=robot.a_max_mps2)
    assert goal["trajectory"]["times_s"][-1] <= 1.3 * bound_s
    assert len(goal["trajectory"]["times_s"]) == len(points)
    assert np.all(np.diff(goal["trajectory"]["times_s"]) > 0)
    ground_truth = SurfaceDistance.from_ply(demo_dataset / "mesh.ply")
    clearance_m = ground_truth(resample(points, 0.01))
    assert clearance_m.min() >= ROBOT_RADIUS_M, f"trajectory comes within {clearance_m.min():.3f} m of the world"
    end_to_tv_m = float(object_distance(demo_world, "tv")(points[-1:])[0])
    assert end_to_tv_m <= 1.0
    tv = next(o for o in json.loads((demo_dataset / "objects.json").read_text()) if o["label"] == "tv")
    assert points[-1][1] < tv["aabb_min"][1]  # in front of the tv (it hangs on the wall y = 5)
    assert tv["aabb_min"][0] <= points[-1][0] <= tv["aabb_max"][0]
