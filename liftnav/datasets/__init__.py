"""Dataset readers behind one interface: len(), [i] and iteration give DatasetFrame in order."""

from pathlib import Path

from liftnav.datasets.calibration import NO_OVERRIDES, CameraOverrides
from liftnav.datasets.frame import DatasetFrame
from liftnav.datasets.redwood import RedwoodDataset
from liftnav.datasets.replica import ReplicaDataset
from liftnav.datasets.tum import TumDataset

Dataset = ReplicaDataset | TumDataset | RedwoodDataset


def open_dataset(path: str | Path, camera: CameraOverrides = NO_OVERRIDES) -> Dataset:
    """The reader for a folder's layout: Replica (NICE-SLAM), TUM RGB-D, or Open3D / Redwood;
    `camera` overrides the intrinsics and depth scale it finds (calibration.py)."""
    path = Path(path)
    if (path / "traj.txt").is_file() and (path / "results").is_dir():
        return ReplicaDataset(path, camera)
    if all((path / name).is_file() for name in ("rgb.txt", "depth.txt", "groundtruth.txt")):
        return TumDataset(path, camera)
    if (path / "trajectory.log").is_file() and (path / "color").is_dir() and (path / "depth").is_dir():
        return RedwoodDataset(path, camera)
    raise ValueError(
        f"{path} is not a dataset LiftNav can read: expected the Replica layout (traj.txt, results/), "
        f"TUM RGB-D (rgb.txt, depth.txt, groundtruth.txt) or Open3D/Redwood (color/, depth/, "
        f"trajectory.log)"
    )


__all__ = [
    "CameraOverrides",
    "Dataset",
    "DatasetFrame",
    "RedwoodDataset",
    "ReplicaDataset",
    "TumDataset",
    "open_dataset",
]
