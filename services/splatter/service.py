"""The splatter's run loop: a frame becomes a keyframe when the camera has moved since the last one
(decided as it arrives, so a slow optimiser loses no keyframe: they wait in a bounded queue); each
keyframe seeds Gaussians and gets its optimisation steps (training.py); between frames the splat
keeps being refined over every keyframe once the stream is idle, and a view asked for pauses that
between two steps. On a CPU the mapper beside it comes first: the process lowers its priority
(SPLATTER_NICE) and, while frames arrive, works only SPLATTER_CPU_SHARE_WHILE_STREAMING of the
time. At 0, the default, keyframes wait in the queue for a pause in the stream (the splatter
takes one in, woken by its arrival, once only one free slot is left, so that keyframes arriving
during its step still find room: none is dropped unless three arrive within one step). Measured
in `liftnav bench splat` on 2 cores: beside a splatter at share 1 the mapper's 640 x 480 rate fell
from 44-56 to 24-27 frames/s, niced or under SCHED_IDLE (29); even seeding alone, with no steps,
cost it a third.
Queryables: `gs/render` (SplatRenderRequest -> SplatView), `gs/snapshot` (writes the .ply),
`gs/ply` (its bytes, for the gateway), and the status (Gaussians, iterations, step time,
keyframes, recent PSNR, backend, device, peak RSS, people kept out).

People stay out of the splat as out of the map: a keyframe's person pixels (its detections, people.py)
neither seed nor train it.
"""

import logging
import os
import resource
import threading
import time
from collections import deque

import cv2
import numpy as np
import torch
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, declare_presence, declare_status, subscribe
from liftnav.compiled import numba
from liftnav.images import decode_frame_images, encode_png
from liftnav.messages import Detections, MessageError, RGBDFrame, SplatRenderRequest, SplatView
from services.splatter import numba_rasterizer
from services.splatter.backends import choose
from services.splatter.people import PeopleFrames
from services.splatter.ply import load_ply, ply_bytes, save_ply
from services.splatter.settings import SplatterSettings
from services.splatter.torch_rasterizer import Camera
from services.splatter.training import Trainer

log = logging.getLogger(__name__)
STREAM_IDLE_S = 1.0  # no frame for this long: the stream is idle, refinement may run


def lower_priority(nice: int) -> None:
    """Every thread of this process (Linux's niceness is per thread; threads started later inherit it)."""
    for task in os.listdir("/proc/self/task"):
        os.setpriority(os.PRIO_PROCESS, int(task), min(19, os.getpriority(os.PRIO_PROCESS, int(task)) + nice))


class Splatter:
    def __init__(self, settings: SplatterSettings, session: zenoh.Session) -> None:
        self.settings, self.session = settings, session
        torch.set_num_threads(settings.torch_threads)  # once, at the start (changing it later is slow)
        numba.set_num_threads(min(settings.torch_threads, numba.config.NUMBA_NUM_THREADS))  # the numba rasterizer's
        cuda = settings.device == "cuda" or (settings.device == "auto" and torch.cuda.is_available())
        self.device = "cuda" if cuda else "cpu"
        self.backend, self.render = choose(settings.backend, self.device)
        if self.backend == "numba":
            log.info("numba rasterizer compiled or loaded from its cache in %.1f s", numba_rasterizer.warm_up())
        if self.device == "cpu" and settings.nice:
            lower_priority(settings.nice)
            log.info("on the CPU: niceness +%d, so the mapper and planner come first", settings.nice)
        self.trainer = Trainer(device=self.device, downscale=settings.downscale, window=settings.window,
                               max_gaussians=settings.max_gaussians, render=self.render,
                               keyframe_translation_m=settings.keyframe_translation_m,
                               keyframe_rotation_deg=settings.keyframe_rotation_deg)  # fmt: skip
        self.lock = threading.Lock()  # the splat
        self.pending_lock = threading.Lock()  # the keyframe queue (the subscriber never waits for a step)
        self._keyframe_arrived = threading.Event()  # wakes the run loop when a keyframe is queued
        self.pending: deque[tuple[RGBDFrame, float]] = deque()  # with when it arrived (monotonic s)
        self.people = PeopleFrames(tuple(settings.people_labels), wait_s=settings.people_wait_ms / 1000)
        self._last_keyframe_pose: np.ndarray | None = None
        self._last_frame_s = -np.inf  # monotonic time of the newest frame: the stream is live within STREAM_IDLE_S
        self.frames_received = self.keyframes_dropped = self.renders = self.renders_waiting = 0
        self.counters = BusCounters()
        path = settings.snapshot_path
        if path is not None and path.is_file():
            try:
                self.trainer.gaussians = load_ply(path, device=self.device)
                log.info("resumed %d Gaussians from %s", len(self.trainer.gaussians), path)
            except ValueError as error:
                log.warning("the snapshot %s is unusable (%s): starting empty", path, error)

    def _on_frame(self, _key: str, frame: RGBDFrame) -> None:
        pose = np.asarray(frame.world_from_camera)
        with self.pending_lock:
            self.frames_received += 1
            self._last_frame_s = time.monotonic()
            last = self._last_keyframe_pose
            if last is not None and not self.trainer.is_keyframe(pose, last):
                return
            self._last_keyframe_pose = pose
            if len(self.pending) >= self.settings.keyframe_queue:
                self.pending.popleft()
                self.keyframes_dropped += 1
                log.warning("the keyframe queue is full (%d): the oldest waiting keyframe is dropped",
                            self.settings.keyframe_queue)  # fmt: skip
            self.pending.append((frame, time.monotonic()))
        self._keyframe_arrived.set()

    def _on_render(self, query: zenoh.Query) -> None:
        try:
            request = SplatRenderRequest.decode(query.payload.to_bytes() if query.payload is not None else b"")
            intrinsics = request.intrinsics
            camera = Camera(torch.tensor(np.linalg.inv(np.asarray(request.world_from_camera)), dtype=torch.float32,
                                         device=self.device), intrinsics.fx_px, intrinsics.fy_px, intrinsics.cx_px,
                            intrinsics.cy_px, intrinsics.width_px, intrinsics.height_px)  # fmt: skip
            with self.pending_lock:
                self.renders_waiting += 1  # the optimiser pauses between steps: a view asked for comes first
            try:
                with self.lock, torch.no_grad():
                    started = time.perf_counter()
                    gaussians = self.trainer.gaussians
                    if gaussians is None or not len(gaussians):
                        query.reply_err("the splat is empty: no frame has reached the splatter yet")
                        return
                    out = self.render(gaussians, camera)
                    count = len(gaussians)
                    render_ms = (time.perf_counter() - started) * 1000
            finally:
                with self.pending_lock:
                    self.renders_waiting -= 1
            rgb = (out.rgb.clamp(0, 1) * 255).round().to(torch.uint8).cpu().numpy()
            depth_mm = (out.depth / out.alpha.clamp(min=1e-3) * 1000).clamp(0, 65535).round().cpu().numpy()
            depth_mm = np.where(out.alpha.cpu().numpy() > 0.5, depth_mm, 0).astype(np.uint16)
            view = SplatView(
                robot_id=self.settings.robot_id,
                gaussians=count,
                render_ms=render_ms,
                color_png=encode_png(cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)),
                depth_png=encode_png(depth_mm),
            )
            query.reply(keys.splat_render(self.settings.robot_id), view.encode())
            self.renders += 1
        except MessageError as error:
            self.counters.count("dropped", str(query.key_expr))
            query.reply_err(f"not a SplatRenderRequest: {error}")
        finally:
            query.drop()

    def _on_snapshot(self, query: zenoh.Query) -> None:
        try:
            path = self.settings.snapshot_path
            with self.lock:
                gaussians = self.trainer.gaussians
                if path is None:
                    query.reply_err("SPLATTER_SNAPSHOT_PATH is not set: nowhere to write the splat")
                elif gaussians is None:
                    query.reply_err("the splat is empty: nothing to save")
                else:
                    query.reply(keys.splat_snapshot(self.settings.robot_id), str(save_ply(gaussians, path)).encode())
        finally:
            query.drop()

    def _on_ply(self, query: zenoh.Query) -> None:
        try:
            with self.lock:
                gaussians = self.trainer.gaussians
                if gaussians is None or not len(gaussians):
                    query.reply_err("the splat is empty: no frame has reached the splatter yet")
                    return
                data = ply_bytes(gaussians)
            query.reply(keys.splat_ply(self.settings.robot_id), data)
        finally:
            query.drop()

    def streaming(self) -> bool:
        return time.monotonic() - self._last_frame_s < STREAM_IDLE_S

    def describe(self) -> dict:
        t = self.trainer
        return {
            "robot_id": self.settings.robot_id,
            "backend": self.backend,
            "device": self.device,
            "gaussians": 0 if t.gaussians is None else len(t.gaussians),
            "keyframes": len(t.keyframes),
            "iterations": t.iterations,
            "step_ms": None if not t.iterations else round(1000 * t.step_seconds / t.iterations, 1),
            "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
            "recent_keyframe_psnr_db": None if t.recent_psnr_db is None else round(t.recent_psnr_db, 2),
            "frames_received": self.frames_received,
            "keyframes_waiting": len(self.pending),
            "streaming": self.streaming(),
            "cpu_share_while_streaming": self.settings.cpu_share_while_streaming if self.device == "cpu" else 1.0,
            "keyframes_dropped": self.keyframes_dropped,
            "people": self.people.status(),
            "renders": self.renders,
            "bus": self.counters.as_dict(),
        }

    def _work_once(self) -> bool:
        """One keyframe or one refinement step; False when there was nothing to do."""
        with self.pending_lock:
            if self.renders_waiting:
                return False
            frame, arrived_s = self.pending[0] if self.pending else (None, 0.0)
            shape = None if frame is None else (frame.intrinsics.height_px, frame.intrinsics.width_px)
            people = None if frame is None else self.people.verdict(frame.frame_id, arrived_s, shape)
            if people is not None and not people.ready:
                return False  # its detections are on their way
            if frame is not None:
                self.pending.popleft()
        with self.lock:
            if frame is not None:
                try:
                    depth, rgb = decode_frame_images(frame, with_color=True)
                except (ValueError, cv2.error) as error:  # logged, counted and dropped: the splat goes on
                    self.counters.count("dropped", keys.rgbd(frame.robot_id))
                    log.warning("frame %d of %s is no keyframe: %s", frame.frame_id, frame.robot_id, error)
                    return True
                pose = np.asarray(frame.world_from_camera)
                depth_m = (depth / frame.depth_scale_per_m).astype(np.float32)
                ignored = people.mask if people.mask is not None and people.mask.shape == depth_m.shape else None
                self.trainer.add_keyframe(rgb, depth_m, frame.intrinsics.matrix(), pose, ignored)
                self.trainer.step(self.settings.iterations_per_keyframe)
                return True
            if self.settings.refine_while_idle and self.trainer.keyframes and not self.streaming():
                self.trainer.step(1, every_keyframe=True)
                return True
        return False

    def run(self, stop: threading.Event) -> None:
        robot = self.settings.robot_id
        declared = [
            subscribe(self.session, keys.rgbd(robot), RGBDFrame, self._on_frame, self.counters),
            subscribe(
                self.session,
                keys.detections(robot),
                Detections,
                lambda _k, m: self.people.on_detections(m),
                self.counters,
            ),  # fmt: skip
            self.session.declare_queryable(keys.splat_render(robot), self._on_render),
            self.session.declare_queryable(keys.splat_snapshot(robot), self._on_snapshot),
            self.session.declare_queryable(keys.splat_ply(robot), self._on_ply),
            declare_status(self.session, "splatter", self.describe),
            declare_presence(self.session, "splatter"),
        ]
        log.info("splatter for %s ready (%s rasterizer on %s)", robot, self.backend, self.device)
        try:
            share = self.settings.cpu_share_while_streaming if self.device == "cpu" else 1.0
            while not stop.is_set():
                started, yielding = time.monotonic(), share < 1.0 and self.streaming()
                if yielding and share == 0.0 and len(self.pending) < self.settings.keyframe_queue - 1:
                    self._keyframe_arrived.wait(0.05)  # keyframes wait for a pause, unless one slot is left
                    self._keyframe_arrived.clear()
                elif not self._work_once():
                    stop.wait(0.01)
                elif yielding and share > 0.0:  # the mapper beside it comes first
                    stop.wait((time.monotonic() - started) * (1.0 - share) / share)
        finally:
            for entity in declared:
                entity.undeclare()
