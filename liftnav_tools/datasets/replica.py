"""Replica as NICE-SLAM lays it out (results/frame*.jpg, results/depth*.png, traj.txt).

Camera parameters come from cam_params.json (or another calibration file, calibration.py) in the
folder or its parent, else NICE-SLAM's Replica defaults (1200 x 680, fx = fy = 600, cx = 599.5,
cy = 339.5, depth scale 6553.5), with a warning.
"""

import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from liftnav.messages import CameraIntrinsics
from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides, resolve_camera
from liftnav_tools.datasets.frame import DatasetFrame

NICE_SLAM_REPLICA_CAMERA = {"w": 1200, "h": 680, "fx": 600.0, "fy": 600.0, "cx": 599.5, "cy": 339.5, "scale": 6553.5}


class ReplicaDataset:
    def __init__(self, root: Path, camera: CameraOverrides = NO_OVERRIDES) -> None:
        self.root = Path(root)
        default = NICE_SLAM_REPLICA_CAMERA
        resolved = resolve_camera(
            self.root,
            camera,
            default=CameraIntrinsics(
                width_px=default["w"],
                height_px=default["h"],
                fx_px=default["fx"],
                fy_px=default["fy"],
                cx_px=default["cx"],
                cy_px=default["cy"],
            ),
            default_name="NICE-SLAM's Replica default",
            depth_scale_per_m=default["scale"],
            depth_scale_name="NICE-SLAM's Replica default",
        )
        self.intrinsics, self.depth_scale_per_m = resolved.intrinsics, resolved.depth_scale_per_m
        rows = np.loadtxt(self.root / "traj.txt", ndmin=2)
        if rows.shape[1] != 16:
            raise ValueError(f"{self.root / 'traj.txt'}: expected 16 numbers per line, got {rows.shape[1]}")
        self.world_from_camera = rows.reshape(-1, 4, 4)
        self.instance_labels: dict[int, str] = {}
        if (self.root / "instances.json").is_file():
            self.instance_labels = {
                int(k): v for k, v in json.loads((self.root / "instances.json").read_text()).items()
            }

    def __len__(self) -> int:
        return len(self.world_from_camera)

    def __getitem__(self, i: int) -> DatasetFrame:
        results = self.root / "results"
        color = results / f"frame{i:06d}.jpg"
        color_encoding = "jpeg"
        if not color.is_file():
            color, color_encoding = results / f"frame{i:06d}.png", "png"
        instance = results / f"instance{i:06d}.png"
        return DatasetFrame(
            frame_id=i,
            world_from_camera=self.world_from_camera[i],
            intrinsics=self.intrinsics,
            color_encoding=color_encoding,
            color=color.read_bytes(),
            depth_png=(results / f"depth{i:06d}.png").read_bytes(),
            depth_scale_per_m=self.depth_scale_per_m,
            instance_png=instance.read_bytes() if instance.is_file() else None,
            instance_labels=self.instance_labels,
        )

    def __iter__(self) -> Iterator[DatasetFrame]:
        return (self[i] for i in range(len(self)))
