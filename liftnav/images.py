"""Image encoding for the bus and datasets: colour as JPEG/PNG, depth and instance ids as uint16 PNG."""

import cv2
import numpy as np


def encode_png(image: np.ndarray) -> bytes:
    ok, data = cv2.imencode(".png", image)
    if not ok:
        raise ValueError(f"cannot PNG-encode an image of shape {image.shape} {image.dtype}")
    return data.tobytes()


def _decode(data: bytes, flags: int) -> np.ndarray | None:
    if not data:
        return None
    try:
        return cv2.imdecode(np.frombuffer(data, np.uint8), flags)
    except cv2.error:
        return None


def decode_rgb(data: bytes) -> np.ndarray:
    """JPEG or PNG bytes -> (H, W, 3) uint8 RGB."""
    image = _decode(data, cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("colour bytes are not a decodable JPEG or PNG image")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def decode_uint16_png(data: bytes) -> np.ndarray:
    """16-bit PNG bytes -> (H, W) uint16."""
    image = _decode(data, cv2.IMREAD_UNCHANGED)
    if image is None or image.ndim != 2 or image.dtype != np.uint16:
        raise ValueError("bytes are not a single-channel 16-bit PNG")
    return image


def decode_frame_images(frame, *, with_color: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """An RGBDFrame's images: (uint16 depth (H, W), uint8 RGB (H, W, 3) or None); ValueError if
    they do not decode or do not fit the frame's intrinsics."""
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
