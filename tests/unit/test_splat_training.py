"""The splat's online optimisation on the demo world's frames: seeds where the splat is thin reproduce
a keyframe roughly, and Adam steps on colour and depth raise its PSNR well above that."""

import numpy as np
import torch

from liftnav.images import decode_rgb, decode_uint16_png
from liftnav_tools.datasets import open_dataset
from services.splatter.losses import psnr_db
from services.splatter.torch_rasterizer import render
from services.splatter.training import Trainer


def keyframe_psnr(trainer: Trainer) -> list[float]:
    with torch.no_grad():
        return [psnr_db(render(trainer.gaussians, k.camera).rgb, k.rgb) for k in trainer.keyframes]


def test_seeding_covers_new_views_only_and_steps_fit_the_keyframes(demo_dataset):
    torch.manual_seed(0)
    dataset = open_dataset(demo_dataset, up_axis="z")
    trainer = Trainer(downscale=4)
    seeded = []
    for i in (0, 2):  # two nearby views: the second adds Gaussians only where the first left it thin
        frame = dataset[i]
        depth_m = (decode_uint16_png(frame.depth_png) / frame.depth_scale_per_m).astype(np.float32)
        seeded.append(trainer.add_keyframe(decode_rgb(frame.color), depth_m, frame.intrinsics.matrix(),
                                           np.asarray(frame.world_from_camera)))  # fmt: skip
    assert seeded[0] == 4800 and 0 < seeded[1] < seeded[0] / 2  # 320 x 240 in 4 px blocks, then the new part
    before = keyframe_psnr(trainer)
    trainer.step(30, every_keyframe=True)
    after = keyframe_psnr(trainer)
    assert min(before) > 15 and min(after) > min(before) + 5, (before, after)
    assert trainer.iterations == 30 and trainer.recent_psnr_db is not None
