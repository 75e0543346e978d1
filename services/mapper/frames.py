"""RGB-D frames as the mapper holds them: decoded and checked against their intrinsics, and the
recent ones it can raycast fused depth for."""

from dataclasses import dataclass

import numpy as np

from liftnav.messages import CameraIntrinsics, RGBDFrame


@dataclass(frozen=True)
class PreparedFrame:
    """A frame with its images decoded (done on the bus thread: OpenCV releases the GIL, so
    decoding overlaps the integration of the previous frame)."""

    frame: RGBDFrame
    depth: np.ndarray
    color: np.ndarray | None


@dataclass(frozen=True)
class RecentFrame:
    stamp_ns: int
    world_from_camera: tuple
    intrinsics: CameraIntrinsics
    block_keys: np.ndarray
