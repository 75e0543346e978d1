"""Dataset readers behind one interface: iterate DatasetFrame in order."""

from pathlib import Path

from liftnav.datasets.frame import DatasetFrame
from liftnav.datasets.replica import ReplicaDataset


def open_dataset(path: str | Path) -> ReplicaDataset:
    path = Path(path)
    if (path / "traj.txt").is_file() and (path / "results").is_dir():
        return ReplicaDataset(path)
    raise ValueError(
        f"{path} is not a dataset LiftNav can read: expected the Replica layout "
        f"(traj.txt and results/frame*.jpg, results/depth*.png)"
    )


__all__ = ["DatasetFrame", "ReplicaDataset", "open_dataset"]
