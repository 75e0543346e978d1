"""`liftnav play`: publish a dataset's frames and poses on the bus at a chosen rate, or in step
with the robot's mapper: each frame once the mapper has fused the one before, as fast as it
takes them, none coalesced. In step, frames are stamped as a recording at rate_hz that ends
when the playing starts (stamps never in the future), so what the services time by stamps (the
mapper's carving rate) sees the same stream at any speed.

The camera is the robot body here, so each frame's world_from_camera is also published as the
robot's pose (world_from_base). With drift (sim/pose_drift.py) both carry the pose a drifting
odometry would report, and each loop closure's corrections go on `<robot>/pose/corrections`.
"""

import logging
import threading
import time

import numpy as np
import zenoh
from tqdm import tqdm

from liftnav import keys
from liftnav.bus import declare_publisher
from liftnav.messages import FusedDepth, MessageError, PoseCorrection, PoseCorrections, RGBDFrame, RobotPose
from liftnav_tools.datasets.frame import DatasetFrame
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams

log = logging.getLogger(__name__)


def frame_message(frame: DatasetFrame, robot_id: str, stamp_ns: int, world_from_camera=None) -> RGBDFrame:
    """The frame as the bus carries it, at its own pose or the one given (a drifted one)."""
    pose = frame.world_from_camera if world_from_camera is None else world_from_camera
    return RGBDFrame(
        robot_id=robot_id,
        frame_id=frame.frame_id,
        stamp_ns=stamp_ns,
        world_from_camera=np.asarray(pose).tolist(),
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
    in_step_with_mapper: bool = False,
    mapper_timeout_s: float = 10.0,
    subscriber_timeout_s: float = 10.0,
    drift: DriftParams | None = None,
) -> int:
    """Publishes every frame `loops` times at rate_hz, or with in_step_with_mapper each frame
    after the mapper's fused depth of the one before, stamped 1/rate_hz apart (a mapper that does
    not answer within mapper_timeout_s is logged and the stream goes on); returns the number of
    frames published. The first frame waits until something subscribes to the robot's frames (a
    session that has just connected learns of the subscribers a moment later, and its first frames
    went nowhere), at most subscriber_timeout_s, then plays to whoever is there, saying so. With
    drift, the poses drift and loops close (sim/pose_drift.py), each closure logged."""
    if rate_hz <= 0:
        raise ValueError("rate_hz must be positive")
    rgbd_pub = declare_publisher(session, keys.rgbd(robot_id))  # a recording reaches the bus whole
    pose_pub = declare_publisher(session, keys.pose(robot_id))
    reporter = _PoseReporter(session, robot_id, drift)
    fused = MapperProgress(session, robot_id) if in_step_with_mapper else None
    _wait_for_a_subscriber(rgbd_pub, subscriber_timeout_s, stop)
    period_s = 1.0 / rate_hz
    published = 0
    next_time = time.monotonic()
    total = len(dataset) * loops
    first_stamp_ns = time.time_ns() - round(total * period_s * 1e9)  # in step: a recording ending now
    try:
        with tqdm(total=total, desc=f"playing to {robot_id}", unit="frame", disable=not show_progress) as bar:
            for _ in range(loops):
                for frame in dataset:
                    if stop is not None and stop.is_set():
                        return published
                    if fused is None:
                        reporter.publish(rgbd_pub, pose_pub, frame, time.time_ns())
                        next_time += period_s
                        time.sleep(max(0.0, next_time - time.monotonic()))
                    else:
                        reporter.publish(rgbd_pub, pose_pub, frame, first_stamp_ns + round(published * period_s * 1e9))
                        fused.wait_for(frame.frame_id, mapper_timeout_s)
                    published += 1
                    bar.update()
    finally:
        if fused is not None:
            fused.close()
    closures = "" if drift is None else f", {len(reporter.drifting.closures)} loop closures corrected"
    log.info("published %d frames to %s%s", published, robot_id, closures)
    return published


def _wait_for_a_subscriber(publisher: zenoh.Publisher, timeout_s: float, stop: threading.Event | None) -> None:
    deadline = time.monotonic() + timeout_s
    if not publisher.matching_status.matching and timeout_s > 0:
        log.info("waiting up to %.0f s for a subscriber of %s", timeout_s, publisher.key_expr)
    while not publisher.matching_status.matching:
        if time.monotonic() > deadline or (stop is not None and stop.is_set()):
            log.warning("nothing subscribes to %s after %.0f s; playing anyway", publisher.key_expr, timeout_s)
            return
        time.sleep(0.01)


class _PoseReporter:
    """Each frame's pose as the robot reports it: the dataset's, or drifted; and the loop
    closures' corrections on the bus."""

    def __init__(self, session: zenoh.Session, robot_id: str, drift: DriftParams | None) -> None:
        self.robot_id = robot_id
        self.drifting = None if drift is None else DriftingPoses(drift)
        self._corrections_pub = declare_publisher(session, keys.pose_corrections(robot_id))
        self._stamps: dict[int, int] = {}  # each frame's stamp as published

    def publish(self, rgbd_pub, pose_pub, frame: DatasetFrame, stamp_ns: int) -> None:
        self._stamps[frame.frame_id] = stamp_ns
        pose, closure = np.asarray(frame.world_from_camera), None
        if self.drifting is not None:
            pose, closure = self.drifting.step(frame.frame_id, stamp_ns, pose)
        rgbd_pub.put(frame_message(frame, self.robot_id, stamp_ns, pose).encode())
        pose_pub.put(RobotPose(robot_id=self.robot_id, stamp_ns=stamp_ns, world_from_base=pose.tolist()).encode())
        if frame.corrections:  # a recording's own (a bag's map -> odom jump), of frames played before
            corrections = [PoseCorrection(frame_id=i, stamp_ns=self._stamps.get(i, 0), world_from_camera=p.tolist())
                           for i, p in frame.corrections]  # fmt: skip
            message = PoseCorrections(robot_id=self.robot_id, stamp_ns=stamp_ns, reason="the recording's map -> odom",
                                      corrections=corrections)  # fmt: skip
            self._corrections_pub.put(message.encode())
            log.info("frame %d: the recording's map -> odom jumped; %d earlier frames corrected", frame.frame_id,
                     len(corrections))  # fmt: skip
        if closure is not None:
            message = PoseCorrections(robot_id=self.robot_id, stamp_ns=stamp_ns, corrections=closure.corrections)
            self._corrections_pub.put(message.encode())
            log.info("loop closed at frame %d (back at frame %d): %d keyframe poses corrected, the drift was %.3f m",
                     closure.frame_id, closure.with_frame_id, len(closure.corrections), closure.drift_m)  # fmt: skip


class MapperProgress:
    """The frames whose fused depth the robot's mapper has published (it does once per fused
    frame, MAPPER_FUSED_DEPTH_EVERY_N=1)."""

    def __init__(self, session: zenoh.Session, robot_id: str) -> None:
        self.robot_id = robot_id
        self._seen: set[int] = set()
        self._cond = threading.Condition()
        self._subscriber = session.declare_subscriber(keys.fused_depth(robot_id), self._on_depth)

    def _on_depth(self, sample: zenoh.Sample) -> None:
        try:
            frame_id = FusedDepth.decode(sample.payload.to_bytes()).frame_id
        except MessageError as exc:
            log.warning("a fused depth message on %s is unusable: %s", sample.key_expr, exc)
            return
        with self._cond:
            self._seen.add(frame_id)
            self._cond.notify_all()

    def wait_for(self, frame_id: int, timeout_s: float) -> bool:
        with self._cond:
            if self._cond.wait_for(lambda: frame_id in self._seen, timeout_s):
                self._seen.discard(frame_id)
                return True
        log.warning(
            "the mapper of %s published no fused depth of frame %d within %.0f s; playing on without it",
            self.robot_id,
            frame_id,
            timeout_s,
        )
        return False

    def close(self) -> None:
        self._subscriber.undeclare()
