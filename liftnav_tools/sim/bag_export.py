"""A rendered world (its Replica-layout folder) written as a ROS bag a RealSense robot would
record: rosbag2 with MCAP or sqlite3 storage, or ROS 1 .bag.

/camera/color/image_raw/compressed          sensor_msgs/CompressedImage (the render's JPEG bytes)
/camera/aligned_depth_to_color/image_raw    sensor_msgs/Image 16UC1, millimetres
/camera/color/camera_info                   sensor_msgs/CameraInfo (plumb_bob, no distortion)
/tf                                         tf2_msgs/TFMessage: map -> camera_color_optical_frame
/liftnav/sim/instance                       sensor_msgs/Image mono16: the simulator's instance ids,
                                            so the sim detector works from a bag
/liftnav/sim/instance_labels                std_msgs/String: JSON {id: label}, once, first

Frames are stamped at 10 Hz from STREAM_START_NS. The ground truth (mesh.ply, objects.json,
instances.json) is copied beside the bag.
"""

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from liftnav.images import decode_uint16_png
from liftnav.ros.messages import ROS1, ROS2, build, header, transform_stamped
from liftnav_tools.datasets import open_dataset

STREAM_START_NS = 1_700_000_000_000_000_000
FRAME_PERIOD_NS = 100_000_000
TOPICS = {
    "colour": ("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage"),
    "depth": ("/camera/aligned_depth_to_color/image_raw", "sensor_msgs/msg/Image"),
    "camera_info": ("/camera/color/camera_info", "sensor_msgs/msg/CameraInfo"),
    "tf": ("/tf", "tf2_msgs/msg/TFMessage"),
    "instance": ("/liftnav/sim/instance", "sensor_msgs/msg/Image"),
    "instance_labels": ("/liftnav/sim/instance_labels", "std_msgs/msg/String"),
}
WORLD_FRAME, CAMERA_FRAME = "map", "camera_color_optical_frame"
BAG_FORMATS = ("mcap", "sqlite3", "bag")
GROUND_TRUTH = ("mesh.ply", "objects.json", "instances.json")


class _Bag:
    """One writer behind the three formats: add(topic key, stamp, message)."""

    def __init__(self, out_dir: Path, fmt: str) -> None:
        self.store = ROS1 if fmt == "bag" else ROS2
        if fmt == "bag":
            from rosbags.rosbag1 import Writer

            out_dir.mkdir(parents=True, exist_ok=True)
            self.path = out_dir / f"{out_dir.name}.bag"
            self.writer = Writer(self.path)
            self.serialize = self.store.serialize_ros1
        else:
            from rosbags.rosbag2 import StoragePlugin, Writer

            plugin = StoragePlugin.MCAP if fmt == "mcap" else StoragePlugin.SQLITE3
            self.writer = Writer(out_dir, version=9, storage_plugin=plugin)
            self.path = out_dir / f"{out_dir.name}.{'mcap' if fmt == 'mcap' else 'db3'}"
            self.serialize = self.store.serialize_cdr
        self.writer.open()
        self.connections = {
            key: self.writer.add_connection(topic, msgtype, typestore=self.store)
            for key, (topic, msgtype) in TOPICS.items()
        }

    def add(self, key: str, stamp: int, message) -> None:
        self.writer.write(self.connections[key], stamp, self.serialize(message, TOPICS[key][1]))

    def close(self) -> None:
        self.writer.close()


def _image(store, stamp, frame_id, array: np.ndarray, encoding: str):
    return build(
        store,
        "sensor_msgs/msg/Image",
        header=header(store, stamp, frame_id),
        height=array.shape[0],
        width=array.shape[1],
        encoding=encoding,
        is_bigendian=0,
        step=array.shape[1] * array.dtype.itemsize * (array.shape[2] if array.ndim == 3 else 1),
        data=np.frombuffer(np.ascontiguousarray(array).tobytes(), np.uint8),
    )


def _camera_info(store, stamp, intrinsics):
    k = [intrinsics.fx_px, 0.0, intrinsics.cx_px, 0.0, intrinsics.fy_px, intrinsics.cy_px, 0.0, 0.0, 1.0]
    p = [intrinsics.fx_px, 0.0, intrinsics.cx_px, 0.0, 0.0, intrinsics.fy_px, intrinsics.cy_px, 0.0, 0.0, 0.0, 1.0, 0.0]
    roi = build(store, "sensor_msgs/msg/RegionOfInterest", x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return build(
        store,
        "sensor_msgs/msg/CameraInfo",
        header=header(store, stamp, CAMERA_FRAME),
        height=intrinsics.height_px,
        width=intrinsics.width_px,
        distortion_model="plumb_bob",
        d=np.zeros(5),
        k=np.asarray(k, float),
        r=np.eye(3).reshape(-1),
        p=np.asarray(p, float),
        binning_x=0,
        binning_y=0,
        roi=roi,
    )


def export_bag(dataset_dir: Path, out_dir: Path, fmt: str, *, show_progress: bool = True) -> Path:
    """Writes the dataset as a bag in out_dir (which must not exist yet); returns the bag file."""
    if fmt not in BAG_FORMATS:
        raise ValueError(f"unknown bag format {fmt!r}; choose {', '.join(BAG_FORMATS)}")
    out_dir = Path(out_dir)
    if out_dir.exists():
        raise ValueError(f"{out_dir} exists already: a bag is written into a new folder")
    dataset = open_dataset(dataset_dir, up_axis="z")
    bag = _Bag(out_dir, fmt)
    store = bag.store
    try:
        labels = json.loads((Path(dataset_dir) / "instances.json").read_text())
        bag.add("instance_labels", STREAM_START_NS, build(store, "std_msgs/msg/String", data=json.dumps(labels)))
        for i, frame in enumerate(tqdm(dataset, desc=f"writing {fmt}", unit="frame", disable=not show_progress)):
            stamp = STREAM_START_NS + i * FRAME_PERIOD_NS
            tf = transform_stamped(store, stamp, WORLD_FRAME, CAMERA_FRAME, np.asarray(frame.world_from_camera))
            bag.add("tf", stamp, build(store, "tf2_msgs/msg/TFMessage", transforms=[tf]))
            bag.add("camera_info", stamp, _camera_info(store, stamp, frame.intrinsics))
            colour = build(
                store,
                "sensor_msgs/msg/CompressedImage",
                header=header(store, stamp, CAMERA_FRAME),
                format="jpeg" if frame.color_encoding == "jpeg" else "png",
                data=np.frombuffer(frame.color, np.uint8),
            )
            bag.add("colour", stamp, colour)
            depth_m = decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m
            depth_mm = np.clip(np.round(depth_m * 1000.0), 0, 65535).astype(np.uint16)
            bag.add("depth", stamp, _image(store, stamp, CAMERA_FRAME, depth_mm, "16UC1"))
            if frame.instance_png is not None:
                instance = cv2.imdecode(np.frombuffer(frame.instance_png, np.uint8), cv2.IMREAD_UNCHANGED)
                bag.add("instance", stamp, _image(store, stamp, CAMERA_FRAME, instance.astype(np.uint16), "mono16"))
    finally:
        bag.close()
    for name in GROUND_TRUTH:
        if (Path(dataset_dir) / name).exists():
            shutil.copy(Path(dataset_dir) / name, out_dir / name)
    return bag.path
