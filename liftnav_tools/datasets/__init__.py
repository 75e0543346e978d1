"""Dataset readers behind one interface: len(), [i] and iteration give DatasetFrame in order."""

from pathlib import Path

from liftnav_tools.datasets.calibration import NO_OVERRIDES, CameraOverrides
from liftnav_tools.datasets.frame import DatasetFrame
from liftnav_tools.datasets.realsense_bag import RealSenseBagDataset, is_realsense_sdk_bag
from liftnav_tools.datasets.redwood import RedwoodDataset
from liftnav_tools.datasets.replica import ReplicaDataset
from liftnav_tools.datasets.rosbag import DEFAULT_TOPICS, BagDataset, BagTopics, is_bag
from liftnav_tools.datasets.seven_scenes import SevenScenesDataset, is_seven_scenes
from liftnav_tools.datasets.tum import TumDataset
from liftnav_tools.datasets.up_aligned import UpAligned, up_aligned
from liftnav_tools.gravity import AUTO

Dataset = (
    ReplicaDataset | TumDataset | RedwoodDataset | SevenScenesDataset | BagDataset | RealSenseBagDataset | UpAligned
)


def open_dataset(
    path: str | Path, camera: CameraOverrides = NO_OVERRIDES, up_axis: str = AUTO, topics: BagTopics = DEFAULT_TOPICS
) -> Dataset:
    """The reader for a folder's layout: Replica (NICE-SLAM), TUM RGB-D, Open3D / Redwood, a
    7-Scenes / 3DMatch folder (seven_scenes.py), a RealSense SDK recording (realsense_bag.py) or a
    ROS bag (.bag, rosbag2 folder, .mcap; `topics` picks its streams, rosbag.py); `camera`
    overrides the intrinsics and depth scale it finds (calibration.py); poses are turned so that
    z is up (up_axis: a named axis, or `auto`: found on the floor, floor.py)."""
    return up_aligned(_reader(Path(path), camera, topics), up_axis)


def _reader(path: Path, camera: CameraOverrides, topics: BagTopics):
    if is_bag(path):
        if is_realsense_sdk_bag(path):
            return RealSenseBagDataset(path, camera, topics.tolerance_ms)
        return BagDataset(path, camera, topics)
    if (path / "traj.txt").is_file() and (path / "results").is_dir():
        return ReplicaDataset(path, camera)
    if all((path / name).is_file() for name in ("rgb.txt", "depth.txt", "groundtruth.txt")):
        return TumDataset(path, camera)
    if (path / "trajectory.log").is_file() and (path / "color").is_dir() and (path / "depth").is_dir():
        return RedwoodDataset(path, camera)
    if is_seven_scenes(path):
        return SevenScenesDataset(path, camera)
    raise ValueError(
        f"{path} is not a dataset LiftNav can read: expected the Replica layout (traj.txt, results/), "
        f"TUM RGB-D (rgb.txt, depth.txt, groundtruth.txt), Open3D/Redwood (color/, depth/, "
        f"trajectory.log), 7-Scenes/3DMatch (frame-N.color/.depth/.pose, camera-intrinsics.txt) "
        f"or a ROS bag (.bag, .mcap, or a rosbag2 folder with metadata.yaml)"
    )


__all__ = [
    "BagDataset",
    "BagTopics",
    "CameraOverrides",
    "Dataset",
    "DatasetFrame",
    "RedwoodDataset",
    "RealSenseBagDataset",
    "ReplicaDataset",
    "SevenScenesDataset",
    "TumDataset",
    "UpAligned",
    "open_dataset",
]
