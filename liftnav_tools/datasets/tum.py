"""TUM RGB-D (Sturm et al., IROS 2012): rgb.txt, depth.txt, groundtruth.txt in a sequence folder.

Colour frames are associated with the depth image and the ground-truth pose nearest in time
(within max_difference_s, 0.02 s as in the benchmark's associate.py); depth is uint16 with 5000
units per metre; intrinsics come from a calibration file in the folder or its parent
(calibration.py), else the published calibration of the freiburg1/2/3 camera the folder name
names, else the ROS default, with a warning. Poses are camera-to-world (optical frame).
"""

from collections.abc import Iterator
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from liftnav.messages import CameraIntrinsics
from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides, resolve_camera
from liftnav_tools.datasets.frame import DatasetFrame

TUM_DEPTH_SCALE_PER_M = 5000.0
TUM_CAMERAS = {  # fx, fy, cx, cy (vision.in.tum.de, "File Formats": calibrated intrinsics)
    "freiburg1": (517.3, 516.5, 318.6, 255.3),
    "freiburg2": (520.9, 521.0, 325.1, 249.7),
    "freiburg3": (535.4, 539.2, 320.1, 247.6),
}
ROS_DEFAULT_CAMERA = (525.0, 525.0, 319.5, 239.5)


def read_list(path: Path) -> list[tuple[float, list[str]]]:
    """Lines 'timestamp value ...' of a TUM list file, comments skipped."""
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            stamp, *values = line.split()
            rows.append((float(stamp), values))
    return rows


def nearest(stamps: np.ndarray, stamp: float) -> int:
    i = int(np.searchsorted(stamps, stamp))
    candidates = [j for j in (i - 1, i) if 0 <= j < len(stamps)]
    return min(candidates, key=lambda j: abs(stamps[j] - stamp))


def camera_for(root: Path) -> tuple[str | None, tuple[float, float, float, float]]:
    """(the freiburg camera the folder name names, or None, and its fx, fy, cx, cy)."""
    for name, camera in TUM_CAMERAS.items():
        if name in root.name:
            return name, camera
    return None, ROS_DEFAULT_CAMERA


class TumDataset:
    def __init__(self, root: Path, camera: CameraOverrides = NO_OVERRIDES, *, max_difference_s: float = 0.02) -> None:
        self.root = Path(root)
        named, (fx, fy, cx, cy) = camera_for(self.root)
        resolved = resolve_camera(
            self.root,
            camera,
            default=CameraIntrinsics(width_px=640, height_px=480, fx_px=fx, fy_px=fy, cx_px=cx, cy_px=cy),
            default_name=f"the {named} calibration"
            if named
            else "the ROS default (the folder names no freiburg camera)",
            default_is_calibrated=named is not None,
            depth_scale_per_m=TUM_DEPTH_SCALE_PER_M,
            depth_scale_name="the TUM format",
        )
        self.intrinsics, self.depth_scale_per_m = resolved.intrinsics, resolved.depth_scale_per_m
        rgb = read_list(self.root / "rgb.txt")
        depth = read_list(self.root / "depth.txt")
        truth = read_list(self.root / "groundtruth.txt")
        if not rgb or not depth or not truth:
            raise ValueError(f"{self.root}: rgb.txt, depth.txt and groundtruth.txt must all list entries")
        depth_stamps = np.array([s for s, _ in depth])
        truth_stamps = np.array([s for s, _ in truth])
        self._frames = []
        for stamp, (color_file, *_) in rgb:
            d, t = nearest(depth_stamps, stamp), nearest(truth_stamps, stamp)
            if abs(depth_stamps[d] - stamp) <= max_difference_s and abs(truth_stamps[t] - stamp) <= max_difference_s:
                values = [float(v) for v in truth[t][1][:7]]
                world_from_camera = np.eye(4)
                world_from_camera[:3, :3] = Rotation.from_quat(values[3:7]).as_matrix()  # qx qy qz qw
                world_from_camera[:3, 3] = values[:3]
                self._frames.append((stamp, color_file, depth[d][1][0], world_from_camera))

    def __len__(self) -> int:
        return len(self._frames)

    def __getitem__(self, i: int) -> DatasetFrame:
        _, color_file, depth_file, world_from_camera = self._frames[i]
        return DatasetFrame(
            frame_id=i,
            world_from_camera=world_from_camera,
            intrinsics=self.intrinsics,
            color_encoding="png" if color_file.endswith(".png") else "jpeg",
            color=(self.root / color_file).read_bytes(),
            depth_png=(self.root / depth_file).read_bytes(),
            depth_scale_per_m=self.depth_scale_per_m,
        )

    def __iter__(self) -> Iterator[DatasetFrame]:
        return (self[i] for i in range(len(self)))
