"""sensor_msgs/Image, CompressedImage and CameraInfo to LiftNav's forms: colour as RGB uint8 or
JPEG/PNG bytes, depth in metres or as a millimetre PNG, intrinsics."""

import cv2
import numpy as np

from liftnav.images import encode_png
from liftnav.messages import CameraIntrinsics
from liftnav.ros.messages import field

DEPTH_PNG_UNITS_PER_M = 1000.0  # the depth LiftNav hands on from ROS: uint16 millimetres

COLOUR_ENCODINGS = {"rgb8": (3, None), "bgr8": (3, cv2.COLOR_BGR2RGB), "rgba8": (4, cv2.COLOR_RGBA2RGB),
                    "bgra8": (4, cv2.COLOR_BGRA2RGB), "mono8": (1, cv2.COLOR_GRAY2RGB)}  # fmt: skip
DEPTH_ENCODINGS = {"16uc1": (np.uint16, 1000.0), "mono16": (np.uint16, 1000.0), "32fc1": (np.float32, 1.0)}


def _rows(message, dtype, channels: int) -> np.ndarray:
    height, width, step = int(message.height), int(message.width), int(message.step)
    itemsize = np.dtype(dtype).itemsize
    data = np.frombuffer(memoryview(field(message, "data")), np.uint8)
    if step < width * channels * itemsize or len(data) < step * height:
        raise ValueError(
            f"a {message.encoding} image of {width} x {height} with step {step} needs {step * height} bytes, "
            f"it has {len(data)}"
        )
    rows = data[: step * height].reshape(height, step)[:, : width * channels * itemsize]
    big_endian = bool(message.is_bigendian)
    values = rows.copy().view(np.dtype(dtype).newbyteorder(">" if big_endian else "<"))
    return values.reshape(height, width, channels).astype(dtype)


def colour_rgb(message) -> np.ndarray:
    """(H, W, 3) uint8 RGB from an Image (rgb8, bgr8, rgba8, bgra8, mono8) or a CompressedImage."""
    if hasattr(message, "format"):  # CompressedImage: jpeg or png bytes
        decoded = cv2.imdecode(np.frombuffer(memoryview(message.data), np.uint8), cv2.IMREAD_COLOR)
        if decoded is None:
            raise ValueError(f"a CompressedImage ({message.format!r}) that OpenCV cannot decode")
        return cv2.cvtColor(decoded, cv2.COLOR_BGR2RGB)
    encoding = message.encoding.lower()
    if encoding not in COLOUR_ENCODINGS:
        raise ValueError(f"colour encoding {message.encoding!r} is not one of {', '.join(COLOUR_ENCODINGS)}")
    channels, conversion = COLOUR_ENCODINGS[encoding]
    image = _rows(message, np.uint8, channels)
    image = image[..., 0] if channels == 1 else image
    return np.ascontiguousarray(image if conversion is None else cv2.cvtColor(image, conversion))


def depth_m(message) -> np.ndarray:
    """(H, W) float32 metres from an Image (16UC1 / mono16 in mm, 32FC1 in m); 0 where unknown."""
    encoding = message.encoding.lower()
    if encoding not in DEPTH_ENCODINGS:
        raise ValueError(f"depth encoding {message.encoding!r} is not 16UC1 (mm), mono16 (mm) or 32FC1 (m)")
    dtype, units_per_m = DEPTH_ENCODINGS[encoding]
    depth = _rows(message, dtype, 1)[..., 0].astype(np.float32) / units_per_m
    depth[~np.isfinite(depth)] = 0.0
    return depth


def mono16(message) -> np.ndarray:
    """(H, W) uint16 of a 16UC1 / mono16 Image as it is (e.g. the simulator's instance ids)."""
    if message.encoding.lower() not in ("16uc1", "mono16"):
        raise ValueError(f"encoding {message.encoding!r} is not 16UC1 / mono16")
    return _rows(message, np.uint16, 1)[..., 0]


def colour_bytes(message) -> tuple[str, bytes]:
    """(jpeg or png, bytes): a JPEG / PNG CompressedImage as it is, anything else as JPEG."""
    if hasattr(message, "format") and any(k in message.format.lower() for k in ("jpeg", "jpg", "png")):
        return ("png" if "png" in message.format.lower() else "jpeg"), bytes(memoryview(message.data))
    bgr = cv2.cvtColor(colour_rgb(message), cv2.COLOR_RGB2BGR)
    return "jpeg", cv2.imencode(".jpg", bgr, [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()


def depth_png(depth_m_image: np.ndarray) -> bytes:
    """Metres -> uint16 PNG in DEPTH_PNG_UNITS_PER_M (millimetres), clipped to its range."""
    return encode_png(np.clip(np.round(depth_m_image * DEPTH_PNG_UNITS_PER_M), 0, 65535).astype(np.uint16))


def intrinsics_of(info) -> CameraIntrinsics:
    """A CameraInfo's pinhole (K); ValueError when K is no camera matrix."""
    k = np.asarray(field(info, "k"), float)
    if k.shape != (9,) or k[0] <= 0 or k[4] <= 0:
        raise ValueError(f"the camera info's K {k.tolist()} is not a camera matrix")
    return CameraIntrinsics(width_px=int(info.width), height_px=int(info.height), fx_px=float(k[0]),
                            fy_px=float(k[4]), cx_px=float(k[2]), cy_px=float(k[5]))  # fmt: skip
