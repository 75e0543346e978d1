"""Open3D / Redwood RGB-D folders: color/, depth/ (uint16 PNG, 1000 units per metre),
trajectory.log (camera-to-world, Open3D's log format) and an intrinsics JSON in Open3D's
PinholeCameraIntrinsic format (column-major `intrinsic_matrix`) in the folder or its parent
(calibration.py); without one, the PrimeSense default (fx = fy = 525, cx = 319.5, cy = 239.5 at
640 x 480), with a warning."""

from collections.abc import Iterator
from pathlib import Path

import numpy as np

from liftnav.messages import CameraIntrinsics
from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides, resolve_camera
from liftnav_tools.datasets.frame import DatasetFrame

REDWOOD_DEPTH_SCALE_PER_M = 1000.0
PRIMESENSE_DEFAULT = CameraIntrinsics(width_px=640, height_px=480, fx_px=525.0, fy_px=525.0, cx_px=319.5, cy_px=239.5)


def read_trajectory_log(path: Path) -> list[np.ndarray]:
    """world_from_camera 4x4 per frame: blocks of a metadata line and four matrix rows."""
    lines = [line.split() for line in path.read_text().splitlines() if line.strip()]
    if len(lines) % 5:
        raise ValueError(f"{path}: expected blocks of 5 lines (metadata + 4 rows), got {len(lines)} lines")
    return [np.array(lines[i + 1 : i + 5], float) for i in range(0, len(lines), 5)]


class RedwoodDataset:
    def __init__(self, root: Path, camera: CameraOverrides = NO_OVERRIDES) -> None:
        self.root = Path(root)
        resolved = resolve_camera(
            self.root,
            camera,
            default=PRIMESENSE_DEFAULT,
            default_name="the PrimeSense default",
            depth_scale_per_m=REDWOOD_DEPTH_SCALE_PER_M,
            depth_scale_name="the Redwood convention",
        )
        self.intrinsics, self.depth_scale_per_m = resolved.intrinsics, resolved.depth_scale_per_m
        self.colors = sorted(p for p in (self.root / "color").iterdir() if p.suffix.lower() in (".jpg", ".png"))
        self.depths = sorted((self.root / "depth").glob("*.png"))
        self.poses = read_trajectory_log(self.root / "trajectory.log")
        if not len(self.colors) == len(self.depths) == len(self.poses):
            raise ValueError(
                f"{self.root}: {len(self.colors)} colour images, {len(self.depths)} depth images and "
                f"{len(self.poses)} poses; they must match one to one"
            )

    def __len__(self) -> int:
        return len(self.poses)

    def __getitem__(self, i: int) -> DatasetFrame:
        color = self.colors[i]
        return DatasetFrame(
            frame_id=i,
            world_from_camera=self.poses[i],
            intrinsics=self.intrinsics,
            color_encoding="png" if color.suffix.lower() == ".png" else "jpeg",
            color=color.read_bytes(),
            depth_png=self.depths[i].read_bytes(),
            depth_scale_per_m=self.depth_scale_per_m,
        )

    def __iter__(self) -> Iterator[DatasetFrame]:
        return (self[i] for i in range(len(self)))
