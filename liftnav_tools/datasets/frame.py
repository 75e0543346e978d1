"""One frame of a recorded RGB-D stream, as readers hand it to `liftnav play` and benchmarks."""

from dataclasses import dataclass, field

import numpy as np

from liftnav.messages import CameraIntrinsics


@dataclass
class DatasetFrame:
    frame_id: int
    world_from_camera: np.ndarray  # 4x4, OpenCV camera convention
    intrinsics: CameraIntrinsics
    color_encoding: str  # "jpeg" or "png": the file's own bytes are forwarded as they are
    color: bytes
    depth_png: bytes  # uint16 PNG
    depth_scale_per_m: float
    instance_png: bytes | None = None
    instance_labels: dict[int, str] = field(default_factory=dict)
    # revised poses of earlier frames known once this one is played (a bag's map -> odom jump):
    # (frame_id, world_from_camera 4x4) each, in the dataset's world frame
    corrections: tuple[tuple[int, np.ndarray], ...] = ()
