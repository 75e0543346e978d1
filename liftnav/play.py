"""`liftnav play`: publish a dataset's frames and poses on the bus at a chosen rate.

The camera is the robot body here, so each frame's world_from_camera is also published as the
robot's pose (world_from_base).
"""

import logging
import threading
import time

import numpy as np
import zenoh
from tqdm import tqdm

from liftnav import keys
from liftnav.datasets.frame import DatasetFrame
from liftnav.messages import RGBDFrame, RobotPose

log = logging.getLogger(__name__)


def frame_message(frame: DatasetFrame, robot_id: str, stamp_ns: int) -> RGBDFrame:
    return RGBDFrame(
        robot_id=robot_id,
        frame_id=frame.frame_id,
        stamp_ns=stamp_ns,
        world_from_camera=frame.world_from_camera.tolist(),
        intrinsics=frame.intrinsics,
        color_encoding=frame.color_encoding,
        color=frame.color,
        depth_png=frame.depth_png,
        depth_scale_per_m=frame.depth_scale_per_m,
        instance_png=frame.instance_png,
        instance_labels=frame.instance_labels,
    )


def play(
    session: zenoh.Session,
    dataset,
    *,
    robot_id: str,
    rate_hz: float,
    loops: int = 1,
    stop: threading.Event | None = None,
    show_progress: bool = True,
) -> int:
    """Publishes every frame `loops` times at rate_hz; returns the number of frames published."""
    if rate_hz <= 0:
        raise ValueError("rate_hz must be positive")
    rgbd_pub = session.declare_publisher(keys.rgbd(robot_id))
    pose_pub = session.declare_publisher(keys.pose(robot_id))
    period_s = 1.0 / rate_hz
    published = 0
    next_time = time.monotonic()
    total = len(dataset) * loops
    with tqdm(total=total, desc=f"playing to {robot_id}", unit="frame", disable=not show_progress) as bar:
        for _ in range(loops):
            for frame in dataset:
                if stop is not None and stop.is_set():
                    return published
                stamp_ns = time.time_ns()
                rgbd_pub.put(frame_message(frame, robot_id, stamp_ns).encode())
                pose_pub.put(
                    RobotPose(
                        robot_id=robot_id,
                        stamp_ns=stamp_ns,
                        world_from_base=np.asarray(frame.world_from_camera).tolist(),
                    ).encode()
                )
                published += 1
                bar.update()
                next_time += period_s
                time.sleep(max(0.0, next_time - time.monotonic()))
    log.info("published %d frames to %s", published, robot_id)
    return published
