"""RGB-D frames as the mapper holds them: decoded and checked against their intrinsics, and the
recent ones it can raycast fused depth for."""

from dataclasses import dataclass

import numpy as np

from liftnav.images import decode_rgb, decode_uint16_png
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


def decode_images(frame: RGBDFrame, *, with_color: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """(uint16 depth (H, W), uint8 RGB (H, W, 3) or None); ValueError if they do not fit the frame."""
    expected = (frame.intrinsics.height_px, frame.intrinsics.width_px)
    depth = decode_uint16_png(frame.depth_png)
    if depth.shape != expected:
        raise ValueError(
            f"depth image is {depth.shape[1]}x{depth.shape[0]}, intrinsics say {expected[1]}x{expected[0]}"
        )
    color = None
    if with_color:
        color = decode_rgb(frame.color)
        if color.shape[:2] != expected:
            raise ValueError(
                f"colour image is {color.shape[1]}x{color.shape[0]}, intrinsics say {expected[1]}x{expected[0]}"
            )
    return depth, color
