"""The splatter's run loop: the robot's newest frame becomes a keyframe when the camera has moved
(training.py), each keyframe gets its optimisation steps, and between frames the splat keeps being
refined over every keyframe. Queryables: `gs/render` (SplatRenderRequest -> SplatView), `gs/snapshot`
(writes the .ply), and the status (Gaussians, iterations, keyframes, recent PSNR, backend, device).
"""

import logging
import threading
import time

import cv2
import numpy as np
import torch
import zenoh

from liftnav import keys
from liftnav.bus import BusCounters, declare_presence, declare_status, subscribe
from liftnav.images import decode_rgb, decode_uint16_png, encode_png
from liftnav.messages import MessageError, RGBDFrame, SplatRenderRequest, SplatView
from services.splatter.ply import load_ply, save_ply
from services.splatter.settings import SplatterSettings
from services.splatter.torch_rasterizer import Camera, render
from services.splatter.training import Trainer

log = logging.getLogger(__name__)


class Splatter:
    def __init__(self, settings: SplatterSettings, session: zenoh.Session) -> None:
        self.settings, self.session = settings, session
        torch.set_num_threads(settings.torch_threads)  # once, at the start (changing it later is slow)
        cuda = settings.device == "cuda" or (settings.device == "auto" and torch.cuda.is_available())
        self.device = "cuda" if cuda else "cpu"
        self.trainer = Trainer(device=self.device, downscale=settings.downscale, window=settings.window,
                               max_gaussians=settings.max_gaussians)  # fmt: skip
        self.lock = threading.Lock()
        self.newest: RGBDFrame | None = None
        self.frames_received = self.frames_skipped = self.renders = 0
        self.counters = BusCounters()
        path = settings.snapshot_path
        if path is not None and path.is_file():
            try:
                self.trainer.gaussians = load_ply(path, device=self.device)
                log.info("resumed %d Gaussians from %s", len(self.trainer.gaussians), path)
            except ValueError as error:
                log.warning("the snapshot %s is unusable (%s): starting empty", path, error)

    def _on_frame(self, _key: str, frame: RGBDFrame) -> None:
        with self.lock:
            self.frames_skipped += self.newest is not None  # only the newest frame is looked at
            self.newest = frame
            self.frames_received += 1

    def _on_render(self, query: zenoh.Query) -> None:
        try:
            request = SplatRenderRequest.decode(query.payload.to_bytes() if query.payload is not None else b"")
            intrinsics = request.intrinsics
            camera = Camera(torch.tensor(np.linalg.inv(np.asarray(request.world_from_camera)), dtype=torch.float32,
                                         device=self.device), intrinsics.fx_px, intrinsics.fy_px, intrinsics.cx_px,
                            intrinsics.cy_px, intrinsics.width_px, intrinsics.height_px)  # fmt: skip
            started = time.perf_counter()
            with self.lock, torch.no_grad():
                gaussians = self.trainer.gaussians
                if gaussians is None or not len(gaussians):
                    query.reply_err("the splat is empty: no frame has reached the splatter yet")
                    return
                out = render(gaussians, camera)
                count = len(gaussians)
            rgb = (out.rgb.clamp(0, 1) * 255).round().to(torch.uint8).cpu().numpy()
            depth_mm = (out.depth / out.alpha.clamp(min=1e-3) * 1000).clamp(0, 65535).round().cpu().numpy()
            depth_mm = np.where(out.alpha.cpu().numpy() > 0.5, depth_mm, 0).astype(np.uint16)
            view = SplatView(
                robot_id=self.settings.robot_id,
                gaussians=count,
                render_ms=(time.perf_counter() - started) * 1000,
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

    def describe(self) -> dict:
        t = self.trainer
        return {
            "robot_id": self.settings.robot_id,
            "backend": "torch",
            "device": self.device,
            "gaussians": 0 if t.gaussians is None else len(t.gaussians),
            "keyframes": len(t.keyframes),
            "iterations": t.iterations,
            "recent_keyframe_psnr_db": None if t.recent_psnr_db is None else round(t.recent_psnr_db, 2),
            "frames_received": self.frames_received,
            "frames_skipped": self.frames_skipped,
            "renders": self.renders,
            "bus": self.counters.as_dict(),
        }

    def _work_once(self) -> bool:
        """One keyframe or one refinement step; False when there was nothing to do."""
        with self.lock:
            frame, self.newest = self.newest, None
            if frame is not None:
                pose = np.asarray(frame.world_from_camera)
                if self.trainer.is_keyframe(pose):
                    depth_m = (decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m).astype(np.float32)
                    self.trainer.add_keyframe(decode_rgb(frame.color), depth_m, frame.intrinsics.matrix(), pose)
                    self.trainer.step(self.settings.iterations_per_keyframe)
                return True
            if self.settings.refine_while_idle and self.trainer.keyframes:
                self.trainer.step(1, every_keyframe=True)
                return True
        return False

    def run(self, stop: threading.Event) -> None:
        robot = self.settings.robot_id
        declared = [
            subscribe(self.session, keys.rgbd(robot), RGBDFrame, self._on_frame, self.counters),
            self.session.declare_queryable(keys.splat_render(robot), self._on_render),
            self.session.declare_queryable(keys.splat_snapshot(robot), self._on_snapshot),
            declare_status(self.session, "splatter", self.describe),
            declare_presence(self.session, "splatter"),
        ]
        log.info("splatter for %s ready (torch backend on %s)", robot, self.device)
        try:
            while not stop.is_set():
                if not self._work_once():
                    stop.wait(0.05)
        finally:
            for entity in declared:
                entity.undeclare()
