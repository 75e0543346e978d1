"""The registry follows the room over the bus: a real lifter and gateway, fed frames as the
detector and the mapper publish them (a tv's detections and the fused depth of a camera sliding
past it). The tv moves 1.1 m: the gateway's /v1/events says `moved`, its id kept, and the object
is listed at its new place; then it is taken away: `missing`, listed so, and a goal to it is
refused with a sentence; its history holds every change with the evidence."""

import json
import threading

import httpx
import numpy as np
import pytest

from liftnav import keys
from liftnav.bus import declare_publisher
from liftnav.geometry import invert_rigid, look_at, transform_points
from liftnav.messages import ArrayBlob, CameraIntrinsics, Detection, Detections, FusedDepth, RobotPose
from liftnav_tools.stack import free_tcp_ports
from tests.stack_fixture import running_stack, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"
INTRINSICS = CameraIntrinsics(width_px=320, height_px=240, fx_px=120.0, fy_px=120.0, cx_px=159.5, cy_px=119.5)
PLACE_A_WORLD_M, PLACE_B_WORLD_M = np.array([2.0, -0.5, 1.0]), np.array([2.0, 0.6, 1.0])
CUBE = 0.3 * np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)])


def frame(i: int, place) -> tuple[Detections, FusedDepth]:
    """Frame i: the camera slides along y, looking along +x at a wall 2.5 m ahead; a 0.6 m tv
    cube at `place` (None: taken away) fills its box with the depth of its front face."""
    world_from_camera = look_at([0.0, 0.6 * np.sin(i / 8), 1.0], [2.0, 0.6 * np.sin(i / 8), 1.0])
    depth_m = np.full((240, 320), 2.5, np.float32)
    detections = []
    if place is not None:
        camera = transform_points(invert_rigid(world_from_camera), place + CUBE)
        uv = camera[:, :2] / camera[:, 2:] @ INTRINSICS.matrix()[:2, :2].T + INTRINSICS.matrix()[:2, 2]
        (u0, v0), (u1, v1) = uv.min(axis=0), uv.max(axis=0)
        depth_m[int(v0) : int(v1) + 1, int(u0) : int(u1) + 1] = camera[:, 2].min()
        detections.append(Detection(label="tv", score=0.9, box_xyxy_px=(u0, v0, u1, v1)))
    stamp_ns = int(1e9 + i * 1e8)  # 10 frames a second
    return (
        Detections(robot_id=ROBOT, frame_id=i, stamp_ns=stamp_ns, width_px=320, height_px=240, backend="test",
                   detections=detections),
        FusedDepth(robot_id=ROBOT, frame_id=i, stamp_ns=stamp_ns, world_from_camera=world_from_camera.tolist(),
                   intrinsics=INTRINSICS, depth_m=ArrayBlob.from_array(depth_m)),
    )  # fmt: skip


def test_a_moved_tv_keeps_its_id_and_a_removed_one_is_missing_on_the_bus_and_the_gateway(tmp_path):
    token = "changes-test-token-0123456789"
    with running_stack(tmp_path, ("lifter", "gateway"), http_port=free_tcp_ports(1)[0], token=token) as stack:
        pose = RobotPose(robot_id=ROBOT, stamp_ns=1, world_from_base=np.eye(4).tolist())
        stack.session.put(keys.pose(ROBOT), pose.encode())
        detections_pub = declare_publisher(stack.session, keys.detections(ROBOT))
        depth_pub = declare_publisher(stack.session, keys.fused_depth(ROBOT))
        events, stop = [], threading.Event()

        def listen():  # the dashboard's stream, as a browser's EventSource reads it
            try:
                with stack.client(timeout=None) as client, client.stream("GET", "/v1/events") as stream:
                    kind = None
                    for line in stream.iter_lines():
                        if stop.is_set():
                            return
                        if line.startswith("event: "):
                            kind = line[len("event: "):]
                        elif line.startswith("data: ") and kind == "object_change":
                            events.append(json.loads(line[len("data: "):]))
            except httpx.HTTPError:
                return  # the gateway stopped with the stack

        listener = threading.Thread(target=listen, daemon=True)
        with stack.client(timeout=30) as client:
            until(lambda: client.get(f"/v1/robots/{ROBOT}").status_code == 200, 20, "the gateway knows the robot")
            listener.start()
            until(lambda: stack.service_status("lifter", ROBOT)["frames_joined"] == 0, 20, "the lifter up")

            def play(frames, place):  # each frame weighed before the next (none dropped in its inbox)
                for i in frames:
                    detections, depth = frame(i, place)
                    depth_pub.put(depth.encode())
                    detections_pub.put(detections.encode())
                    until(lambda n=i + 1: stack.service_status("lifter", ROBOT)["frames_joined"] >= n, 10,
                          f"the lifter weighed frame {i}", poll_s=0.01)  # fmt: skip

            play(range(40), PLACE_A_WORLD_M)
            (tv,) = until(lambda: client.get(f"/v1/robots/{ROBOT}/objects").json(), 10, "the tv lifted")
            play(range(40, 80), PLACE_B_WORLD_M)  # moved 1.1 m
            moved = until(lambda: [e for e in events if e["kind"] == "moved"], 10, "a moved event on /v1/events")
            assert moved[0]["object_id"] == tv["id"] and moved[0]["robot_id"] == ROBOT
            assert np.linalg.norm(np.subtract(moved[0]["from_position"], tv["centroid"])) < 0.2
            (now,) = client.get(f"/v1/robots/{ROBOT}/objects").json()
            assert now["id"] == tv["id"] and now["state"] == "present"
            assert np.linalg.norm(np.subtract(now["centroid"], PLACE_B_WORLD_M)) < 0.45

            play(range(80, 100), None)  # taken away
            until(lambda: [e for e in events if e["kind"] == "missing"], 10, "a missing event on /v1/events")
            (gone,) = client.get(f"/v1/robots/{ROBOT}/objects").json()
            assert gone["state"] == "missing"
            refused = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
            assert refused.status_code == 409 and f"the tv (object {tv['id']}) is missing" in refused.json()["detail"]
            history = client.get(f"/v1/robots/{ROBOT}/objects/{tv['id']}/history").json()
            assert [c["kind"] for c in history][0] == "appeared" and [c["kind"] for c in history][-1] == "missing"
            assert "moved" in [c["kind"] for c in history] and all(c["evidence"] for c in history)
            unknown = client.get(f"/v1/robots/{ROBOT}/objects/99/history")
            assert unknown.status_code == 404 and "never held object 99" in unknown.json()["detail"]
        stop.set()
