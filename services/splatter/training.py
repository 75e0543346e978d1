"""The splat's online optimisation (GSFusion's loop): keyframes by motion, Gaussians seeded where a
keyframe shows the splat thin, then Adam steps on colour L1 + D-SSIM and depth L1 over a window of
recent keyframes, the newest drawn half the time; the same steps go on while the stream is idle."""

import random
import time
from dataclasses import dataclass

import cv2
import numpy as np
import torch

from services.splatter.gaussians import Gaussians
from services.splatter.losses import photometric, psnr_db
from services.splatter.seeding import concatenated, seed
from services.splatter.torch_rasterizer import Camera
from services.splatter.torch_rasterizer import render as torch_render

LEARNING_RATES = {
    "means": 1e-3,
    "log_scales": 5e-3,
    "quaternions": 1e-3,
    "opacity_logits": 5e-2,
    "sh_dc": 2.5e-3 / 0.28,
}
DEPTH_WEIGHT = 0.1


@dataclass
class Keyframe:
    rgb: torch.Tensor  # (h, w, 3) 0..1 at training size
    depth_m: torch.Tensor  # (h, w), 0 where unknown
    camera: Camera
    world_from_camera: np.ndarray
    ignored: torch.Tensor | None = None  # (h, w) bool: pixels left out (people, people.py)


def _rotation_deg(a: np.ndarray, b: np.ndarray) -> float:
    cos = (np.trace(a[:3, :3].T @ b[:3, :3]) - 1) / 2
    return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


class Trainer:
    def __init__(self, *, device: str = "cpu", downscale: int = 2, window: int = 8, max_gaussians: int = 200_000,
                 keyframe_translation_m: float = 0.15, keyframe_rotation_deg: float = 12.0,
                 render=torch_render) -> None:  # fmt: skip
        self.device, self.downscale, self.window, self.max_gaussians = device, downscale, window, max_gaussians
        self.render = render  # a rasterizer backend (backends.py)
        self.keyframe_translation_m, self.keyframe_rotation_deg = keyframe_translation_m, keyframe_rotation_deg
        self.gaussians: Gaussians | None = None
        self.keyframes: list[Keyframe] = []
        self.iterations = 0
        self.step_seconds = 0.0  # spent in optimisation steps, all told
        self.recent_psnr_db: float | None = None
        self._optimizer = None

    def is_keyframe(self, world_from_camera: np.ndarray, last: np.ndarray | None = None) -> bool:
        """Whether the camera moved enough since the last keyframe (or since `last`, a pose)."""
        if last is None and not self.keyframes:
            return True
        last = self.keyframes[-1].world_from_camera if last is None else last
        moved = np.linalg.norm(world_from_camera[:3, 3] - last[:3, 3])
        return (
            moved >= self.keyframe_translation_m or _rotation_deg(last, world_from_camera) >= self.keyframe_rotation_deg
        )

    def camera(self, world_from_camera: np.ndarray, camera_matrix: np.ndarray, width: int, height: int) -> Camera:
        k = self.downscale
        return Camera(
            torch.tensor(np.linalg.inv(world_from_camera), dtype=torch.float32, device=self.device),
            # OpenCV pixel centres: pixel x of the big image is (x + 0.5) / k - 0.5 of the k-times smaller one
            camera_matrix[0, 0] / k, camera_matrix[1, 1] / k, (camera_matrix[0, 2] + 0.5) / k - 0.5,
            (camera_matrix[1, 2] + 0.5) / k - 0.5,
            width // k, height // k,
        )  # fmt: skip

    def add_keyframe(
        self, rgb: np.ndarray, depth_m: np.ndarray, camera_matrix: np.ndarray, world_from_camera, ignored=None
    ) -> int:
        """Keeps the frame (at training size) and seeds Gaussians where the splat is thin; returns how
        many. `ignored` (H, W) bool: pixels that neither seed nor pull the splat (people)."""
        h, w = depth_m.shape
        if ignored is not None:
            depth_m = np.where(ignored, 0.0, depth_m).astype(np.float32)  # no depth: no seed there
        camera = self.camera(world_from_camera, camera_matrix, w, h)
        small_rgb = cv2.resize(rgb, (camera.width, camera.height), interpolation=cv2.INTER_AREA)
        small_depth = cv2.resize(depth_m, (camera.width, camera.height), interpolation=cv2.INTER_NEAREST)
        covered = None
        if self.gaussians is not None and len(self.gaussians):
            with torch.no_grad():
                covered = self.render(self.gaussians, camera).alpha.cpu().numpy()
                covered = cv2.resize(covered, (w, h), interpolation=cv2.INTER_NEAREST)
        new = seed(rgb, depth_m, camera_matrix, world_from_camera, covered, self.device)
        room = self.max_gaussians - (len(self.gaussians) if self.gaussians is not None else 0)
        if room < len(new):
            keep = torch.randperm(len(new))[: max(room, 0)]
            new = Gaussians(*(p[keep] for p in new.parameters()))
        self.gaussians = new if self.gaussians is None else concatenated(self.gaussians, new)
        for p in self.gaussians.parameters():
            p.requires_grad_(True)
        self._optimizer = torch.optim.Adam(
            [
                {"params": [p], "lr": LEARNING_RATES[name]}
                for name, p in zip(LEARNING_RATES, self.gaussians.parameters())
            ]
        )
        small_ignored = None
        if ignored is not None:
            size = (camera.width, camera.height)  # a training pixel with any ignored pixel in it is ignored
            small = cv2.resize(ignored.astype(np.float32), size, interpolation=cv2.INTER_AREA) > 0
            small_ignored = torch.tensor(small, device=self.device)
        self.keyframes.append(Keyframe(
            torch.tensor(small_rgb, dtype=torch.float32, device=self.device) / 255.0,
            torch.tensor(small_depth, dtype=torch.float32, device=self.device), camera, np.asarray(world_from_camera),
            small_ignored,
        ))  # fmt: skip
        return len(new)

    def step(self, iterations: int = 1, *, every_keyframe: bool = False) -> float:
        """Adam steps over the window of recent keyframes (every keyframe: the refinement while the
        stream is idle, so the first rooms are not forgotten); the loss of the last one."""
        if self.gaussians is None or not self.keyframes:
            return 0.0
        window = self.keyframes if every_keyframe else self.keyframes[-self.window :]
        loss_value = 0.0
        for _ in range(iterations):
            started = time.perf_counter()
            keyframe = window[-1] if random.random() < 0.5 else random.choice(window)
            out = self.render(self.gaussians, keyframe.camera)
            known, target = keyframe.depth_m > 0, keyframe.rgb
            if keyframe.ignored is not None:  # those pixels match the render: no pull either way
                target = torch.where(keyframe.ignored[..., None], out.rgb.detach(), target)
                known = known & ~keyframe.ignored
            loss = photometric(out.rgb, target)
            if known.any():
                loss = loss + DEPTH_WEIGHT * torch.abs(out.depth - keyframe.depth_m)[known].mean()
            self._optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self._optimizer.step()
            self.iterations += 1
            self.step_seconds += time.perf_counter() - started
            loss_value = float(loss.detach())
            if keyframe is window[-1]:
                self.recent_psnr_db = psnr_db(out.rgb.detach(), keyframe.rgb)
        return loss_value
