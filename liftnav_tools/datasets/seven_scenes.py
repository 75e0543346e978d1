"""Microsoft 7-Scenes and 3DMatch RGB-D folders: frame-NNNNNN.color.{png,jpg}, frame-NNNNNN.depth.png
(uint16 millimetres; 0 and 65535 are no depth), frame-NNNNNN.pose.txt (4 x 4 camera-to-world, of
the depth camera) and camera-intrinsics.txt (the depth camera's 3 x 3 K; 7-Scenes: fx = fy = 585,
cx = 320, cy = 240). 7-Scenes' world frame is its own, not z up (open_dataset levels it).

7-Scenes' colour and depth are the raw, unregistered Kinect images and the dataset states no
colour calibration: the colour camera sees the room about 10 % wider and a few pixels aside, so a
box drawn on colour lands beside its object in depth. Unless told the images are registered
(`registered=True`), the reader measures the colour camera's scale and shift on the recording's
own edges (registration.py) and hands out colour resampled into the depth camera, so that frames
are registered in the depth camera, at its K and its poses; the figures are logged."""

import logging
import re
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from liftnav.messages import CameraIntrinsics
from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides, read_intrinsics_file
from liftnav_tools.datasets.frame import DatasetFrame
from liftnav_tools.datasets.registration import ColorRegistration, measure_registration

log = logging.getLogger(__name__)

SEVEN_SCENES_DEPTH_SCALE_PER_M = 1000.0
NO_DEPTH_MM = 65535  # 7-Scenes marks missing depth with 0 or 65535
FRAME = re.compile(r"frame-(\d+)\.color\.(png|jpg|jpeg)$", re.IGNORECASE)
REGISTRATION_FRAMES = 10
JPEG_QUALITY = 95


def is_seven_scenes(path: Path) -> bool:
    return (path / "camera-intrinsics.txt").is_file() and any(path.glob("frame-*.pose.txt"))


def read_camera_matrix(path: Path, width_px: int, height_px: int) -> CameraIntrinsics:
    try:
        matrix = np.loadtxt(path, dtype=float).reshape(3, 3)
    except ValueError as exc:
        raise ValueError(f"{path}: expected a 3 x 3 camera matrix ({exc})") from None
    return CameraIntrinsics(
        width_px=width_px,
        height_px=height_px,
        fx_px=matrix[0, 0],
        fy_px=matrix[1, 1],
        cx_px=matrix[0, 2],
        cy_px=matrix[1, 2],
    )


def read_depth_mm(path: Path) -> np.ndarray:
    depth = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if depth is None or depth.dtype != np.uint16 or depth.ndim != 2:
        raise ValueError(f"{path} is not a uint16 depth PNG")
    depth[depth == NO_DEPTH_MM] = 0
    return depth


class SevenScenesDataset:
    def __init__(self, root: Path, camera: CameraOverrides = NO_OVERRIDES, *, registered: bool = False) -> None:
        self.root = Path(root)
        found = sorted((int(m.group(1)), p) for p in self.root.iterdir() if (m := FRAME.match(p.name)))
        if not found:
            raise ValueError(f"{self.root}: no frame-NNNNNN.color.png/.jpg files")
        self.colors = [p for _, p in found]
        self.depths = [self.root / f"frame-{n:06d}.depth.png" for n, _ in found]
        self.pose_files = [self.root / f"frame-{n:06d}.pose.txt" for n, _ in found]
        missing = [p.name for p in self.depths + self.pose_files if not p.is_file()]
        if missing:
            raise ValueError(f"{self.root}: {len(missing)} depth or pose files are missing, e.g. {missing[0]}")
        height, width = read_depth_mm(self.depths[0]).shape
        file_scale, source = None, "camera-intrinsics.txt"
        if camera.intrinsics_file is not None:
            self.intrinsics, file_scale = read_intrinsics_file(camera.intrinsics_file)
            source = str(camera.intrinsics_file)
        else:
            self.intrinsics = read_camera_matrix(self.root / "camera-intrinsics.txt", width, height)
        self.depth_scale_per_m = camera.depth_scale_per_m or file_scale or SEVEN_SCENES_DEPTH_SCALE_PER_M
        log.info(
            "%s: 7-Scenes layout, %d frames; intrinsics from %s; depth %.0f units per metre",
            self.root,
            len(found),
            source,
            self.depth_scale_per_m,
        )
        self.registration: ColorRegistration | None = None
        if not registered:
            self.registration = self._measure_registration()
            log.warning(
                "%s: colour and depth are not registered (7-Scenes states no colour calibration); colour is "
                "resampled into the depth camera: %s, measured on %d frames",
                self.root,
                self.registration.describe(),
                min(REGISTRATION_FRAMES, len(self)),
            )

    def _measure_registration(self) -> ColorRegistration:
        picks = np.unique(np.linspace(0, len(self) - 1, min(REGISTRATION_FRAMES, len(self))).astype(int))
        pairs = [(cv2.imread(str(self.colors[i]), cv2.IMREAD_GRAYSCALE), read_depth_mm(self.depths[i])) for i in picks]
        return measure_registration(pairs)

    def __len__(self) -> int:
        return len(self.colors)

    def __getitem__(self, i: int) -> DatasetFrame:
        world_from_camera = np.loadtxt(self.pose_files[i], dtype=float).reshape(4, 4)
        depth = read_depth_mm(self.depths[i])
        ok, depth_png = cv2.imencode(".png", depth)
        color_path = self.colors[i]
        encoding = "png" if color_path.suffix.lower() == ".png" else "jpeg"
        color = color_path.read_bytes()
        if self.registration is not None:
            registered = self.registration.colour_in_depth_camera(cv2.imread(str(color_path)), depth.shape)
            ok, encoded = cv2.imencode(".jpg", registered, [cv2.IMWRITE_JPEG_QUALITY, JPEG_QUALITY])
            color, encoding = encoded.tobytes(), "jpeg"
        return DatasetFrame(
            frame_id=i,
            world_from_camera=world_from_camera,
            intrinsics=self.intrinsics,
            color_encoding=encoding,
            color=color,
            depth_png=depth_png.tobytes(),
            depth_scale_per_m=self.depth_scale_per_m,
        )

    def __iter__(self) -> Iterator[DatasetFrame]:
        return (self[i] for i in range(len(self)))
