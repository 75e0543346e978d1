"""A SLAM system's loop closure as a ROS 2 robot publishes it: /tf carries map -> odom (identity
while odometry drifts 5 % of the distance) and odom -> camera; at the demo's first loop closure
map -> odom jumps to what puts the camera back where it is. The bridge turns the jump into pose
corrections of the frames it forwarded (liftnav/ros/map_odom.py), and the mapper fuses its map
again from its keyframes at them. Bytes made by rosbags' serialiser (tests/ros_robot.py)."""

import json

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liftnav import keys
from liftnav.messages import MapSlices
from liftnav_tools.datasets import open_dataset
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.play import MapperProgress
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams
from tests.integration.test_mapper_process import full_map
from tests.ros_robot import START_NS, RosPublisher, T, header, publish_frame, transform
from tests.stack_fixture import running_stack, statuses, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"
CAMERA = "camera_color_optical_frame"


def _on_surface(robot_map, surface: SurfaceDistance) -> float:
    occupied = np.argwhere(robot_map.states == MapSlices.OCCUPIED)
    return float(np.mean(surface(robot_map.origin_world_m + (occupied + 0.5) * robot_map.cell_size_m) <= 0.05))


def _status(session, service: str) -> dict:
    replies = [r.ok for r in session.get(keys.status(service, "*"), timeout=3.0) if r.ok is not None]
    return json.loads(replies[0].payload.to_bytes())


def test_a_map_to_odom_jump_in_tf_corrects_the_frames_since_and_the_map_follows(tmp_path, demo_dataset, demo_world):
    frames = list(open_dataset(demo_dataset, up_axis="z"))
    drifting = DriftingPoses(DriftParams(percent=5.0, seed=0))
    vertices, triangles, _ = demo_world.mesh_arrays()
    surface = SurfaceDistance(vertices, triangles)
    env = world_service_env("demo") | {"ros2bridge": {"ROS2BRIDGE_CAMERA_FRAME": CAMERA}}
    with running_stack(tmp_path, ("mapper", "ros2bridge"), robot_id=ROBOT, service_env=env) as stack:
        session = stack.session
        until(lambda: "ros2bridge" in statuses(session), 20, "the bridge's status")
        ros, progress = RosPublisher(session, "rmw_zenoh"), MapperProgress(session, ROBOT)
        map_from_odom, closed_at = np.eye(4), None
        try:
            for i, frame in enumerate(frames):
                ns = START_NS + i * 100_000_000
                if closed_at is None:
                    odom_from_camera, closure = drifting.step(i, ns, frame.world_from_camera)  # odometry drifts
                    if closure is not None:  # SLAM closes the loop: map -> odom takes the drift back
                        closed_at, frozen = i, closure.error
                        map_from_odom = np.linalg.inv(frozen)
                        odom_from_camera = frozen @ np.asarray(frame.world_from_camera)
                else:  # odometry's drift since (none, here) and SLAM's correction of the old
                    odom_from_camera = frozen @ np.asarray(frame.world_from_camera)
                publish_frame(ros, frame, ns, [transform(ns, "map", "odom", map_from_odom),
                                               transform(ns, "odom", CAMERA, odom_from_camera)])  # fmt: skip
                assert progress.wait_for(i, timeout_s=20), f"the mapper never fused frame {i}"
                if closed_at is None and i == 60:
                    drifted = _on_surface(full_map(session), surface)
                if closed_at is not None and i >= closed_at + 5:
                    break
        finally:
            progress.close()
        bridge = until(lambda: (s := statuses(session)["ros2bridge"])["pose_corrections_out"] == 1 and s, 10,
                       "the bridge's correction")  # fmt: skip
        mapper = until(lambda: (s := _status(session, "mapper"))["pose_corrections"]["applied"] == 1 and s, 20,
                       "the mapper following it")  # fmt: skip
        corrected = _on_surface(full_map(session), surface)
        stack.check_alive()
    assert closed_at is not None and bridge["map_odom_jumps"] == 1
    assert mapper["pose_corrections"]["keyframes_moved"] >= 10
    assert "jumped" in stack.log_tail("ros2bridge", lines=40)
    assert corrected >= 0.95 and corrected > drifted + 0.03, (drifted, corrected)


def _path(ns: int, poses: list[tuple[int, np.ndarray]]):
    """A nav_msgs/Path of (stamp, map_from_base) poses, as RTAB-Map's mapPath gives them."""
    stamped = []
    for stamp, pose in poses:
        x, y, z, w = Rotation.from_matrix(pose[:3, :3]).as_quat()
        stamped.append(T["geometry_msgs/msg/PoseStamped"](header=header(stamp, "map"), pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=pose[0, 3], y=pose[1, 3], z=pose[2, 3]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w))))  # fmt: skip
    return T["nav_msgs/msg/Path"](header=header(ns, "map"), poses=stamped)


def test_a_slams_corrected_keyframe_path_corrects_the_frames_at_its_stamps(tmp_path, demo_dataset, demo_world):
    """/tf map -> camera drifting 5 %; at the loop closure the SLAM system publishes its keyframes'
    corrected poses as a nav_msgs/Path (of the camera, here its base frame)."""
    frames = list(open_dataset(demo_dataset, up_axis="z"))
    drifting = DriftingPoses(DriftParams(percent=5.0, seed=0))
    vertices, triangles, _ = demo_world.mesh_arrays()
    surface = SurfaceDistance(vertices, triangles)
    bridge_env = {"ROS2BRIDGE_CAMERA_FRAME": CAMERA, "ROS2BRIDGE_KEYFRAME_PATH_TOPIC": "/rtabmap/mapPath",
                  "ROS2BRIDGE_BASE_FRAME": CAMERA}  # fmt: skip
    env = world_service_env("demo") | {"ros2bridge": bridge_env}
    with running_stack(tmp_path, ("mapper", "ros2bridge"), robot_id=ROBOT, service_env=env) as stack:
        session = stack.session
        until(lambda: "ros2bridge" in statuses(session), 20, "the bridge's status")
        ros, progress = RosPublisher(session, "rmw_zenoh"), MapperProgress(session, ROBOT)
        try:
            for i, frame in enumerate(frames):
                ns = START_NS + i * 100_000_000
                reported, closure = drifting.step(i, ns, frame.world_from_camera)
                publish_frame(ros, frame, ns, [transform(ns, "map", CAMERA, reported)])
                assert progress.wait_for(i, timeout_s=20), f"the mapper never fused frame {i}"
                if closure is not None:
                    drifted = _on_surface(full_map(session), surface)
                    keyframes = [(c.stamp_ns, np.asarray(c.world_from_camera)) for c in closure.corrections]
                    ros.put("/rtabmap/mapPath", "nav_msgs/msg/Path", _path(ns, keyframes), ns)
                    break
        finally:
            progress.close()
        mapper = until(lambda: (s := _status(session, "mapper"))["pose_corrections"]["applied"] == 1 and s, 20,
                       "the mapper following the path")  # fmt: skip
        corrected = _on_surface(full_map(session), surface)
        bridge = statuses(session)["ros2bridge"]
        stack.check_alive()
    assert bridge["pose_corrections_out"] == 1 and bridge["received"]["/rtabmap/mapPath"] == 1, bridge
    assert mapper["pose_corrections"]["keyframes_moved"] >= 10
    assert corrected >= 0.95 and corrected > drifted + 0.03, (drifted, corrected)
