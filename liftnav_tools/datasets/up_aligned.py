"""A dataset seen in a world frame with z up: every pose turned by one rotation (gravity.py)."""

import logging
from dataclasses import replace

import numpy as np

from liftnav_tools.datasets.frame import DatasetFrame
from liftnav_tools.floor import estimate_up
from liftnav_tools.gravity import AUTO, z_up_from, z_up_from_axis

log = logging.getLogger(__name__)


class UpAligned:
    """len(), [i] and iteration as the reader it wraps, each world_from_camera turned into
    zup_from_world @ world_from_camera."""

    def __init__(self, dataset, zup_from_world: np.ndarray, how: str) -> None:
        self.dataset, self.zup_from_world, self.how = dataset, np.asarray(zup_from_world, float), how

    def __getattr__(self, name: str):  # the reader's own (root, intrinsics, depth_scale_per_m, ...)
        return getattr(self.__dict__["dataset"], name)

    def __len__(self) -> int:
        return len(self.dataset)

    def __getitem__(self, index: int) -> DatasetFrame:
        frame = self.dataset[index]
        turn = self.zup_from_world
        corrections = tuple((i, turn @ np.asarray(pose, float)) for i, pose in frame.corrections)
        pose = turn @ np.asarray(frame.world_from_camera, float)
        return replace(frame, world_from_camera=pose, corrections=corrections)

    def __iter__(self):
        for index in range(len(self)):
            yield self[index]


def up_aligned(dataset, up_axis: str):
    """The dataset itself when its z is up (named, or found so), else wrapped in UpAligned."""
    where = getattr(dataset, "root", "the dataset")
    if up_axis == AUTO:
        estimate = estimate_up(dataset)
        zup_from_world, how = z_up_from(estimate.up_world), f"up found by --up-axis auto: {estimate.how}"
        if estimate.how.startswith("no floor"):
            log.warning("%s: %s", where, how)
    else:
        zup_from_world, how = z_up_from_axis(up_axis), f"up axis {up_axis} as given"
    if np.allclose(zup_from_world, np.eye(4)):
        log.info("%s: z is up (%s)", where, how)
        return dataset
    log.warning("%s: the world frame is turned so that z is up (%s)", where, how)
    return UpAligned(dataset, zup_from_world, how)
