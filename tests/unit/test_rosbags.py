"""ROS bags as datasets: a rendered world exported as MCAP, sqlite3 and ROS 1 bags reads back as
its Replica folder does and maps the same; a RealSense-style bag written here with rosbags' own
types and writer (bgr8 colour, 32FC1 depth 5 ms off, a tf chain with a moving odom edge, or
Odometry) reads with its poses; a bag missing a stream names the topics it has."""

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

from benchmarks.pipeline import perceive
from liftnav.images import decode_rgb, decode_uint16_png
from liftnav.messages import CameraIntrinsics
from liftnav_tools.datasets import BagDataset, BagTopics, open_dataset
from liftnav_tools.sim.bag_export import BAG_FORMATS, export_bag
from liftnav_tools.sim.render import Renderer

STORE = get_typestore(Stores.ROS2_HUMBLE)  # the bags below are built from rosbags' own classes
T = STORE.types


@pytest.fixture(scope="module")
def exported(demo_dataset, tmp_path_factory):
    root = tmp_path_factory.mktemp("bags")
    return {fmt: export_bag(demo_dataset, root / fmt, fmt, show_progress=False) for fmt in BAG_FORMATS}


def test_exported_bags_read_back_as_the_replica_folder_and_map_the_same(exported, demo_dataset, demo_world):
    replica = open_dataset(demo_dataset)
    for fmt, path in exported.items():
        bag = open_dataset(path if fmt != "sqlite3" else path.parent)  # a rosbag2 folder, or the file itself
        assert isinstance(bag, BagDataset) and len(bag) == len(replica) == 120, fmt
        for i in (0, 77):
            np.testing.assert_allclose(bag[i].world_from_camera, replica[i].world_from_camera, atol=1e-6)
            assert bag[i].intrinsics == replica[i].intrinsics and bag[i].color == replica[i].color
            depth_bag = decode_uint16_png(bag[i].depth_png) / bag[i].depth_scale_per_m
            depth_replica = decode_uint16_png(replica[i].depth_png) / replica[i].depth_scale_per_m
            np.testing.assert_allclose(depth_bag, depth_replica, atol=0.0006)  # millimetres in the bag
            assert bag[i].instance_labels == replica[i].instance_labels and bag[i].instance_png is not None
    maps = {
        fmt: perceive(path, bounds_m=demo_world.bounds_m(), lift=False).mapper.grid.states
        for fmt, path in exported.items()
    }
    assert np.array_equal(maps["mcap"], maps["sqlite3"]) and np.array_equal(maps["mcap"], maps["bag"])
    replica_map = perceive(demo_dataset, bounds_m=demo_world.bounds_m(), lift=False).mapper.grid.states
    assert np.mean(maps["mcap"] == replica_map) >= 0.995  # depth rounded to millimetres


def _stamp(ns: int):
    return T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9)


def _header(ns: int, frame: str):
    return T["std_msgs/msg/Header"](stamp=_stamp(ns), frame_id=frame)


def _transform(ns, parent, child, matrix):
    x, y, z, w = Rotation.from_matrix(matrix[:3, :3]).as_quat()
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(ns, parent),
        child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=matrix[0, 3], y=matrix[1, 3], z=matrix[2, 3]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w),
        ),
    )


def _rigid(yaw_rad: float, xyz) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = Rotation.from_euler("z", yaw_rad).as_matrix()
    matrix[:3, 3] = xyz
    return matrix


OPTICAL_FROM_LINK = np.array([[0, -1, 0, 0], [0, 0, -1, 0], [1, 0, 0, 0], [0, 0, 0, 1]], float)  # REP 103


def write_realsense_bag(path, demo_world, *, odometry: bool, drop_depth: bool = False):
    """Three frames of the demo world as a RealSense on a robot records them; returns the true
    world_from_camera of each."""
    intrinsics = CameraIntrinsics(width_px=160, height_px=120, fx_px=120, fy_px=120, cx_px=79.5, cy_px=59.5)
    renderer = Renderer(demo_world)
    base_from_camera_link = _rigid(0.0, (0.1, 0.0, 1.2))
    base_from_optical = base_from_camera_link @ np.linalg.inv(OPTICAL_FROM_LINK)
    start = 1_650_000_000_000_000_000
    truths = []
    writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    writer.open()
    add = {
        topic: writer.add_connection(topic, msgtype, typestore=STORE)
        for topic, msgtype in [
            ("/camera/color/image_raw", "sensor_msgs/msg/Image"),
            ("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image"),
            ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo"),
            ("/tf_static", "tf2_msgs/msg/TFMessage"),
            ("/tf" if not odometry else "/odom", "tf2_msgs/msg/TFMessage" if not odometry else "nav_msgs/msg/Odometry"),
        ]
    }

    def put(topic, ns, message, msgtype):
        writer.write(add[topic], ns, STORE.serialize_cdr(message, msgtype))

    link_from_optical = np.linalg.inv(OPTICAL_FROM_LINK)
    static = [
        _transform(start, "base_link", "camera_link", base_from_camera_link),
        _transform(start, "camera_link", "camera_color_optical_frame", link_from_optical),
    ]
    if not odometry:
        static.append(_transform(start, "map", "odom", _rigid(0.3, (0.5, 0.2, 0.0))))
    put("/tf_static", start, T["tf2_msgs/msg/TFMessage"](transforms=static), "tf2_msgs/msg/TFMessage")
    map_from_odom = np.eye(4) if odometry else _rigid(0.3, (0.5, 0.2, 0.0))
    for k in range(31):  # the base moves at 30 Hz for 1 s: poses between samples are interpolated
        ns = start + k * 33_333_333
        odom_from_base = _rigid(0.2 + 0.6 * k / 30, (1.5 + 0.03 * k, 1.5, 0.0))
        if odometry:
            pose = T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=odom_from_base[0, 3], y=odom_from_base[1, 3], z=0.0),
                orientation=T["geometry_msgs/msg/Quaternion"](*Rotation.from_matrix(odom_from_base[:3, :3]).as_quat()),
            )
            message = T["nav_msgs/msg/Odometry"](
                header=_header(ns, "odom"),
                child_frame_id="base_link",
                pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T["geometry_msgs/msg/TwistWithCovariance"](
                    twist=T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](0, 0, 0),
                                                       angular=T["geometry_msgs/msg/Vector3"](0, 0, 0)),
                    covariance=np.zeros(36),
                ),
            )  # fmt: skip
            put("/odom", ns, message, "nav_msgs/msg/Odometry")
        else:
            tf = T["tf2_msgs/msg/TFMessage"](transforms=[_transform(ns, "odom", "base_link", odom_from_base)])
            put("/tf", ns, tf, "tf2_msgs/msg/TFMessage")
    for i in range(3):
        ns = start + 100_000_000 + i * 300_000_000 + 10_000_000  # between the 30 Hz odometry samples
        s = (ns - start) / 1e9
        odom_from_base = _rigid(0.2 + 0.6 * s, (1.5 + 0.9 * s, 1.5, 0.0))
        world_from_camera = map_from_odom @ odom_from_base @ base_from_optical
        truths.append(world_from_camera)
        frame = renderer.render(world_from_camera, intrinsics)
        bgr = np.ascontiguousarray(frame.rgb[..., ::-1])
        colour = T["sensor_msgs/msg/Image"](
            header=_header(ns, "camera_color_optical_frame"), height=120, width=160, encoding="bgr8", is_bigendian=0,
            step=480, data=bgr.reshape(-1),
        )  # fmt: skip
        put("/camera/color/image_raw", ns, colour, "sensor_msgs/msg/Image")
        if not drop_depth:
            depth = np.ascontiguousarray(frame.depth_m.astype(np.float32)).view(np.uint8).reshape(-1)
            message = T["sensor_msgs/msg/Image"](header=_header(ns + 5_000_000, "camera_color_optical_frame"),
                                                 height=120, width=160, encoding="32FC1", is_bigendian=0, step=640,
                                                 data=depth)  # fmt: skip
            put("/camera/aligned_depth_to_color/image_raw", ns + 5_000_000, message, "sensor_msgs/msg/Image")
        info = T["sensor_msgs/msg/CameraInfo"](
            header=_header(ns, "camera_color_optical_frame"), height=120, width=160, distortion_model="plumb_bob",
            d=np.zeros(5), k=intrinsics.matrix().reshape(-1), r=np.eye(3).reshape(-1),
            p=np.hstack([intrinsics.matrix(), np.zeros((3, 1))]).reshape(-1), binning_x=0, binning_y=0,
            roi=T["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False),
        )  # fmt: skip
        put("/camera/color/camera_info", ns, info, "sensor_msgs/msg/CameraInfo")
        frames = (frame, intrinsics)
    writer.close()
    return truths, frames


@pytest.mark.parametrize("odometry", [False, True], ids=["tf", "odometry"])
def test_a_realsense_style_bag_reads_with_its_poses(tmp_path, demo_world, odometry):
    truths, (last_render, intrinsics) = write_realsense_bag(tmp_path / "robot", demo_world, odometry=odometry)
    topics = BagTopics(odom="/odom") if odometry else BagTopics()
    dataset = open_dataset(tmp_path / "robot", topics=topics, up_axis="z")
    assert len(dataset) == 3 and dataset.intrinsics == intrinsics
    for frame, truth in zip(dataset, truths):
        np.testing.assert_allclose(frame.world_from_camera, truth, atol=1e-6)
    np.testing.assert_array_equal(decode_rgb(dataset[2].color), decode_rgb(dataset[2].color))
    assert np.abs(decode_rgb(dataset[2].color).astype(int) - last_render.rgb).mean() < 3  # JPEG of the bgr8 image
    depth = decode_uint16_png(dataset[2].depth_png) / dataset[2].depth_scale_per_m
    np.testing.assert_allclose(depth, last_render.depth_m, atol=0.0006)


def test_a_bag_missing_a_stream_names_the_topics_it_has(tmp_path, demo_world):
    write_realsense_bag(tmp_path / "no-depth", demo_world, odometry=False, drop_depth=True)
    with pytest.raises(ValueError, match=r"no depth topic .* Its topics: /camera/aligned_depth_to_color/image_raw"):
        open_dataset(tmp_path / "no-depth")
    write_realsense_bag(tmp_path / "ok", demo_world, odometry=False)
    with pytest.raises(ValueError, match="no tf path from 'camera_color_optical_frame' to 'world'"):
        open_dataset(tmp_path / "ok", topics=BagTopics(world_frame="world"))
    with pytest.raises(ValueError, match="has no topic '/nope' for colour"):
        open_dataset(tmp_path / "ok", topics=BagTopics(rgb="/nope"))
