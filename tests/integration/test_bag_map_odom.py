"""A bag with a SLAM system's loop closure in it, written here with rosbags' own writer and
types (tests/ros_robot.py's messages): the demo's frames up to its first loop closure with
/tf map -> odom (identity) and odom -> camera (odometry drifting 5 %), then map -> odom jumping
to what takes the drift back. The bag reads with the first frame at the new transform carrying the
corrected poses of the frames before it (liftnav/ros/map_odom.py), and `liftnav play` of it
moves a real mapper's map onto the room's surfaces."""

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

from liftnav.images import decode_rgb, decode_uint16_png
from liftnav.messages import MapSlices
from liftnav_tools.datasets import BagDataset, open_dataset
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.play import play
from liftnav_tools.sim.cache import world_service_env
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams
from tests.integration.test_mapper_process import full_map
from tests.integration.test_ros2_map_odom import _status
from tests.ros_robot import START_NS, STORE, T, header, image, transform
from tests.stack_fixture import running_stack, until

pytestmark = pytest.mark.integration
ROBOT = "robot1"
CAMERA = "camera_color_optical_frame"
TOPICS = {"/camera/color/image_raw": "sensor_msgs/msg/Image", "/camera/aligned_depth_to_color/image_raw":
          "sensor_msgs/msg/Image", "/camera/color/camera_info": "sensor_msgs/msg/CameraInfo",
          "/tf": "tf2_msgs/msg/TFMessage"}  # fmt: skip


def _camera_info(ns: int, intrinsics):
    k = intrinsics.matrix()
    return T["sensor_msgs/msg/CameraInfo"](
        header=header(ns, CAMERA), height=intrinsics.height_px, width=intrinsics.width_px, distortion_model="plumb_bob",
        d=np.zeros(5), k=k.reshape(-1), r=np.eye(3).reshape(-1), p=np.hstack([k, np.zeros((3, 1))]).reshape(-1),
        binning_x=0, binning_y=0,
        roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
    )  # fmt: skip


def write_loop_closure_bag(path, frames) -> tuple[int, list[np.ndarray]]:
    """(the frame the loop closed at, each frame's true world_from_camera)."""
    drifting, map_from_odom, closed_at, truths = DriftingPoses(DriftParams(percent=5.0, seed=0)), np.eye(4), None, []
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    connections = {topic: writer.add_connection(topic, msgtype, typestore=STORE) for topic, msgtype in TOPICS.items()}

    def put(topic, ns, message):
        writer.write(connections[topic], ns, STORE.serialize_cdr(message, TOPICS[topic]))

    try:
        for i, frame in enumerate(frames):
            ns, true = START_NS + i * 100_000_000, np.asarray(frame.world_from_camera)
            if closed_at is None:
                odom_from_camera, closure = drifting.step(i, ns, true)
                if closure is not None:
                    closed_at, frozen = i, closure.error
                    map_from_odom, odom_from_camera = np.linalg.inv(frozen), frozen @ true
            else:
                odom_from_camera = frozen @ true
            tf = [transform(ns, "map", "odom", map_from_odom), transform(ns, "odom", CAMERA, odom_from_camera)]
            put("/tf", ns, T["tf2_msgs/msg/TFMessage"](transforms=tf))
            put("/camera/color/camera_info", ns, _camera_info(ns, frame.intrinsics))
            depth_mm = np.round(decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m * 1000).astype(np.uint16)
            put("/camera/aligned_depth_to_color/image_raw", ns, image(ns, depth_mm, "16UC1"))
            put("/camera/color/image_raw", ns, image(ns, decode_rgb(frame.color), "rgb8"))
            truths.append(true)
            if closed_at is not None and i >= closed_at + 5:
                break
    finally:
        writer.close()
    return closed_at, truths


def test_a_bags_map_to_odom_jump_corrects_the_frames_before_it_and_the_map_follows(tmp_path, demo_dataset, demo_world):
    closed_at, truths = write_loop_closure_bag(tmp_path / "closure", list(open_dataset(demo_dataset, up_axis="z")))
    bag = open_dataset(tmp_path / "closure", up_axis="z")
    assert isinstance(bag, BagDataset) and len(bag) == len(truths)
    carrying = [i for i in range(len(bag)) if bag[i].corrections]
    assert carrying == [closed_at], carrying  # the first frame at the new map -> odom
    corrections = dict(bag[closed_at].corrections)
    assert sorted(corrections) == list(range(closed_at))  # every frame before it
    played = [np.linalg.norm(bag[i].world_from_camera[:3, 3] - truths[i][:3, 3]) for i in corrections]
    fixed = [np.linalg.norm(corrections[i][:3, 3] - truths[i][:3, 3]) for i in corrections]
    assert np.mean(fixed) < 0.5 * np.mean(played) and max(played) > 0.1, (np.mean(played), np.mean(fixed))

    vertices, triangles, _ = demo_world.mesh_arrays()
    surface = SurfaceDistance(vertices, triangles)
    with running_stack(tmp_path, ("mapper",), robot_id=ROBOT, service_env=world_service_env("demo")) as stack:
        play(stack.session, bag, robot_id=ROBOT, rate_hz=10.0, in_step_with_mapper=True, show_progress=False)
        mapper = until(lambda: (s := _status(stack.session, "mapper"))["pose_corrections"]["applied"] == 1 and s, 20,
                       "the mapper following the bag's correction")  # fmt: skip
        robot_map = full_map(stack.session)
    occupied = np.argwhere(robot_map.states == MapSlices.OCCUPIED)
    on_surface = float(np.mean(surface(robot_map.origin_world_m + (occupied + 0.5) * robot_map.cell_size_m) <= 0.05))
    assert mapper["pose_corrections"]["keyframes_moved"] >= 10 and on_surface >= 0.95, on_surface
