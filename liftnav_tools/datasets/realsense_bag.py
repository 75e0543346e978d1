"""RealSense SDK recordings (`.bag` written by the RealSense Viewer or `rs2::recorder`): ROS 1 bags
in the SDK's own topic layout, not realsense-ros's:

    /device_0/sensor_N/Color_0/image/data          sensor_msgs/Image (rgb8, ...)
    /device_0/sensor_N/Depth_0/image/data          sensor_msgs/Image (mono16 / z16, in Depth Units)
    /device_0/sensor_N/<stream>/info/camera_info   sensor_msgs/CameraInfo of each stream
    /device_0/sensor_N/Color_0/tf/0                geometry_msgs/Transform: the depth-to-colour extrinsic
    /device_0/sensor_N/option/Depth Units/value    std_msgs/Float32, metres per depth unit

Depth is the stereo module's raw image, not aligned to colour: it is re-projected into the colour
camera with both cameras' intrinsics and the bag's own extrinsic (depth_alignment.py). The
extrinsic is read as colour_from_depth, librealsense's depth-to-colour extrinsic (a D435 bag:
t = (14.3, 0.6, 0.6) mm; colour edges then lie 2.4 px from the aligned depth's, 8.4 px read the
other way round). The SDK's streams are not synchronised: each colour frame takes the nearest
depth frame within one depth frame period (BagTopics.tolerance_ms when that is longer). The SDK
records no pose: every frame is at one fixed pose (the camera at the world's origin, optical
axes), said in the log; the world is levelled on the floor as for any recording."""

import logging
from pathlib import Path

import numpy as np

from liftnav.ros.images import DEPTH_PNG_UNITS_PER_M, colour_bytes, depth_png, intrinsics_of, mono16
from liftnav.ros.messages import matrix_of, stamp_ns
from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides, read_intrinsics_file
from liftnav_tools.datasets.depth_alignment import depth_in_colour_camera
from liftnav_tools.datasets.frame import DatasetFrame

log = logging.getLogger(__name__)

SDK_PREFIX = "/device_0/"
DEPTH_UNITS_OPTION = "option/Depth Units/value"
DEFAULT_DEPTH_UNITS_M = 0.001  # the SDK's default, when the bag records no Depth Units option


def is_realsense_sdk_bag(path: Path) -> bool:
    """Whether a ROS 1 bag holds the RealSense SDK's image topics."""
    from rosbags.highlevel import AnyReader

    if Path(path).suffix != ".bag":
        return False
    with AnyReader([Path(path)]) as reader:
        return any(c.topic.startswith(SDK_PREFIX) and c.topic.endswith("/image/data") for c in reader.connections)


def _stream_topics(connections, stream: str) -> dict[str, object]:
    """The image, camera info and extrinsic connections of one SDK stream (Color or Depth)."""
    found = {}
    for c in connections:
        if not c.topic.startswith(SDK_PREFIX) or f"/{stream}_" not in c.topic:
            continue
        for part in ("image/data", "info/camera_info", "tf/0"):
            if c.topic.endswith(part) and c.msgcount:
                found.setdefault(part, c)
    return found


class RealSenseBagDataset:
    def __init__(self, path: Path, camera: CameraOverrides = NO_OVERRIDES, tolerance_ms: float = 20.0) -> None:
        from rosbags.highlevel import AnyReader

        self.root = Path(path)
        with AnyReader([self.root]) as reader:
            colour, depth = _stream_topics(reader.connections, "Color"), _stream_topics(reader.connections, "Depth")
            needed = {"Color image/data": colour.get("image/data"), "Color info/camera_info":
                      colour.get("info/camera_info"), "Depth image/data": depth.get("image/data"),
                      "Depth info/camera_info": depth.get("info/camera_info")}  # fmt: skip
            missing = [name for name, c in needed.items() if c is None]
            if missing:
                raise ValueError(
                    f"{self.root} is a RealSense SDK recording without the streams LiftNav needs: "
                    f"{', '.join(f'/device_0/sensor_N/{m.split()[0]}_0/{m.split()[1]}' for m in missing)} "
                    f"(record colour and depth, with their camera info)"
                )
            units = [c for c in reader.connections if c.topic.endswith(DEPTH_UNITS_OPTION)]
            chosen = [*needed.values(), *([colour["tf/0"]] if "tf/0" in colour else []), *units]
            messages: dict[str, list] = {}
            for connection, _, raw in reader.messages(connections=chosen):
                messages.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
        self.intrinsics = intrinsics_of(messages[needed["Color info/camera_info"].topic][0])
        if camera.intrinsics_file is not None:  # the colour camera's, over the bag's
            self.intrinsics = read_intrinsics_file(camera.intrinsics_file)[0]
            log.warning("%s: colour intrinsics from %s, not the bag's camera info", self.root, camera.intrinsics_file)
        self.depth_intrinsics = intrinsics_of(messages[needed["Depth info/camera_info"].topic][0])
        if "tf/0" in colour:
            self.colour_from_depth = matrix_of(messages[colour["tf/0"].topic][0])
            how = f"the bag's extrinsic (t = {np.round(self.colour_from_depth[:3, 3] * 1000, 1).tolist()} mm)"
        else:
            self.colour_from_depth = np.eye(4)
            how = "no extrinsic in the bag: the two cameras taken as one (depth lands a few pixels off)"
            log.warning("%s: %s", self.root, how)
        self.depth_units_m = float(messages[units[0].topic][0].data) if units else DEFAULT_DEPTH_UNITS_M
        if camera.depth_scale_per_m is not None:
            self.depth_units_m = 1.0 / camera.depth_scale_per_m
            log.warning("%s: depth units %g m from --depth-scale, not the bag's", self.root, self.depth_units_m)
        elif not units:
            log.warning("%s: no Depth Units option recorded; taking the SDK default %g m", self.root, 0.001)
        self.depth_scale_per_m = DEPTH_PNG_UNITS_PER_M
        colours = sorted(messages[needed["Color image/data"].topic], key=lambda m: stamp_ns(m.header))
        depths = sorted(messages[needed["Depth image/data"].topic], key=lambda m: stamp_ns(m.header))
        depth_stamps = np.array([stamp_ns(m.header) for m in depths], np.int64)
        period_ns = int(np.median(np.diff(depth_stamps))) if len(depths) > 1 else 0
        self.tolerance_ns = max(int(tolerance_ms * 1e6), period_ns)
        self._pairs = []
        for message in colours:
            k = int(np.argmin(np.abs(depth_stamps - stamp_ns(message.header))))
            if abs(int(depth_stamps[k]) - stamp_ns(message.header)) <= self.tolerance_ns:
                self._pairs.append((message, depths[k]))
        if not self._pairs:
            raise ValueError(f"{self.root}: no colour frame has a depth frame within {self.tolerance_ns / 1e6:.0f} ms")
        self.world_from_camera = np.eye(4)
        log.warning(
            "%s: RealSense SDK recording, %d colour frames paired with depth (within %.0f ms); depth aligned to "
            "colour with %s; the SDK records no pose: every frame at one fixed pose (the camera at the origin)",
            self.root, len(self._pairs), self.tolerance_ns / 1e6, how,
        )  # fmt: skip

    def __len__(self) -> int:
        return len(self._pairs)

    def __getitem__(self, index: int) -> DatasetFrame:
        colour, depth = self._pairs[index]
        depth_m = mono16(depth).astype(np.float32) * self.depth_units_m
        aligned = depth_in_colour_camera(
            depth_m,
            self.depth_intrinsics.matrix(),
            self.intrinsics.matrix(),
            self.colour_from_depth,
            (self.intrinsics.height_px, self.intrinsics.width_px),
        )
        encoding, data = colour_bytes(colour)
        return DatasetFrame(
            frame_id=index,
            world_from_camera=self.world_from_camera.copy(),
            intrinsics=self.intrinsics,
            color_encoding=encoding,
            color=data,
            depth_png=depth_png(aligned),
            depth_scale_per_m=self.depth_scale_per_m,
        )

    def __iter__(self):
        for index in range(len(self)):
            yield self[index]
