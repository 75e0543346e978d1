"""`liftnav bench splat`: the Gaussian splat against the TSDF's own colour, on views it never saw.

Every 8th frame of a rendered (textured) world is held out; the splatter runs as its own process
on a real Zenoh session and gets the other frames over the bus at the stream's rate, then
refines for --refine-s while the stream is idle. Then both maps are rendered from the held-out
poses: the splat through `gs/render` (its own render time is the figure), the TSDF by raycasting
the colour it fused (the same training frames, integrated in this process with the mapper's
settings). The mapper's RGB-D rate at 640 x 480 is measured alone first and then beside the
splatter, in the same run: the mapper's frames then also go out on the bus at 30 Hz, so the
splatter works on a live stream as it would beside a robot's mapper (they enter the splat after
it was scored); and, to tell what the streaming itself costs, while they go to a robot nobody
subscribes to. No mapper runs while the training stream plays. A picture: ground truth, splat, TSDF colour, error.
"""

import itertools
import json
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import torch
from tqdm import tqdm

from benchmarks.mapper import SENSOR_RATE_HZ, run_pass, settings_for
from liftnav import keys
from liftnav.images import decode_rgb, decode_uint16_png
from liftnav.messages import SplatRenderRequest, SplatView
from liftnav_tools.argument_types import positive_float, positive_int
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import LocalStack
from services.mapper.settings import MapperSettings
from services.mapper.tsdf import TsdfMap
from services.splatter.losses import psnr_db, ssim

ROBOT = "bench"
HELD_OUT_EVERY = 8
MAPPER_SIZE = (640, 480)
MAPPER_FRAMES = 90


def _float_image(rgb: np.ndarray) -> torch.Tensor:
    return torch.tensor(rgb, dtype=torch.float32) / 255.0


def _render(session, frame, intrinsics) -> SplatView:
    request = SplatRenderRequest(robot_id=ROBOT, world_from_camera=frame.world_from_camera.tolist(),
                                 intrinsics=intrinsics)  # fmt: skip
    for reply in session.get(keys.splat_render(ROBOT), payload=request.encode(), timeout=60):
        if reply.ok is None:
            raise RuntimeError(f"gs/render failed: {reply.err.payload.to_string()}")
        return SplatView.decode(reply.ok.payload.to_bytes())
    raise TimeoutError("nothing answered gs/render within 60 s")


def _status(session) -> dict:
    for reply in session.get(keys.status("splatter", "*"), timeout=10):
        if reply.ok is not None:
            status = json.loads(reply.ok.payload.to_string())
            if status.get("robot_id") == ROBOT:
                return status
    raise TimeoutError("the splatter's status did not answer within 10 s")


def _mapper_fps(session, world, *, stream_to: str | None) -> float:
    """The mapper's RGB-D rate at 640 x 480 in this process; stream_to: the same frames are also
    published at the sensor's 30 Hz to this robot's rgbd while it runs (ROBOT: the splatter works
    on a live stream as it would beside a robot's mapper; another robot: what the publishing
    alone costs this process)."""
    frames = open_dataset(rendered_world(world, n_frames=MAPPER_FRAMES, width_px=MAPPER_SIZE[0],
                                         height_px=MAPPER_SIZE[1]))  # fmt: skip
    payloads = [frame_message(f, ROBOT, i * 33_000_000).encode() for i, f in enumerate(frames)]
    done = threading.Event()

    def stream() -> None:
        for payload in itertools.cycle(payloads):
            if done.wait(1.0 / SENSOR_RATE_HZ):
                return
            session.put(keys.rgbd(stream_to), payload)

    if stream_to is not None:
        threading.Thread(target=stream, daemon=True).start()
        time.sleep(1.0)  # the stream is live before the mapper starts
    try:
        _, figures = run_pass(session, payloads, settings_for(world, 0.02, integrate_color=True), "mapper RGB-D")
    finally:
        done.set()
    return figures["fps"]


def _picture(rows: list[tuple[np.ndarray, np.ndarray, np.ndarray]], path: Path) -> None:
    tiles = []
    for truth, splat, tsdf in rows:
        error = np.abs(splat.astype(np.int16) - truth.astype(np.int16)).max(axis=2) * 4
        error = cv2.applyColorMap(np.clip(error, 0, 255).astype(np.uint8), cv2.COLORMAP_INFERNO)
        tiles.append(np.hstack([cv2.cvtColor(x, cv2.COLOR_RGB2BGR) for x in (truth, splat, tsdf)] + [error]))
    picture = np.vstack(tiles)
    for column, title in enumerate(("ground truth (held out)", "Gaussian splat", "TSDF colour", "|splat - truth| x4")):
        cv2.putText(picture, title, (column * rows[0][0].shape[1] + 6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45,
                    (255, 255, 255), 1, cv2.LINE_AA)  # fmt: skip
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), picture)



def add_arguments(parser) -> None:
    """`liftnav bench splat`'s arguments."""
    parser.add_argument("--world", default="demo")
    parser.add_argument("--width", type=positive_int, default=320)
    parser.add_argument("--height", type=positive_int, default=240)
    parser.add_argument("--rate-hz", type=positive_float, default=10.0, help="the stream's frame rate")
    parser.add_argument("--refine-s", type=positive_float, default=60.0, help="idle refinement after the stream")
    parser.add_argument("--threads", type=positive_int, default=2, help="the splatter's torch threads")
    parser.add_argument("--out", default="out/bench-splat", help="the picture and the logs ('' for no picture)")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    world = build_world(args.world)
    frames = list(open_dataset(rendered_world(world, width_px=args.width, height_px=args.height)))
    held_out = [f for i, f in enumerate(frames) if i % HELD_OUT_EVERY == HELD_OUT_EVERY - 1]
    training = [f for i, f in enumerate(frames) if i % HELD_OUT_EVERY != HELD_OUT_EVERY - 1]

    tsdf = TsdfMap(MapperSettings().tsdf_params())
    for frame in tqdm(training, desc="TSDF baseline", unit="frame", leave=False):
        tsdf.integrate(decode_uint16_png(frame.depth_png), frame.depth_scale_per_m, frame.intrinsics.matrix(),
                       frame.world_from_camera, color_rgb=decode_rgb(frame.color))  # fmt: skip

    env = {"splatter": {"SPLATTER_TORCH_THREADS": str(args.threads)}}
    log_dir = Path(args.out or "out/bench-splat") / "logs"
    with LocalStack(robot_id=ROBOT, log_dir=log_dir, services=("splatter",), service_env=env) as stack:
        session = stack.session
        mapper_alone_fps = _mapper_fps(session, world, stream_to=None)
        mapper_publishing_fps = _mapper_fps(session, world, stream_to=f"{ROBOT}-unheard")
        period_s = 1.0 / args.rate_hz
        started = time.perf_counter()
        for i, frame in enumerate(tqdm(training, desc="stream", unit="frame", leave=False)):
            time.sleep(max(0.0, started + i * period_s - time.perf_counter()))
            session.put(keys.rgbd(ROBOT), frame_message(frame, ROBOT, time.time_ns()).encode())
        stream_end = time.perf_counter()
        with tqdm(total=int(args.refine_s), desc="refining", unit="s", leave=False) as bar:
            while (elapsed := time.perf_counter() - stream_end) < args.refine_s:
                time.sleep(min(2.0, args.refine_s - elapsed))
                status = _status(session)
                bar.n = int(time.perf_counter() - stream_end)
                bar.set_postfix(gaussians=status["gaussians"], steps=status["iterations"],
                                psnr=status["recent_keyframe_psnr_db"])  # fmt: skip
                bar.refresh()
        status = _status(session)  # the splat as scored: after the stream plus refine_s
        splat_psnr, splat_ssim, tsdf_psnr, tsdf_ssim, render_ms, rows = [], [], [], [], [], []
        for n, frame in enumerate(tqdm(held_out, desc="held-out views", unit="view", leave=False)):
            view = _render(session, frame, frame.intrinsics)
            render_ms.append(view.render_ms)
            truth, splat = decode_rgb(frame.color), decode_rgb(view.color_png)
            colour = tsdf.raycast_color(frame.intrinsics.matrix(), frame.world_from_camera, args.width, args.height)
            t, s, c = _float_image(truth), _float_image(splat), _float_image(colour)
            splat_psnr.append(psnr_db(s, t))
            tsdf_psnr.append(psnr_db(c, t))
            splat_ssim.append(float(ssim(s, t)))
            tsdf_ssim.append(float(ssim(c, t)))
            if n % max(1, len(held_out) // 4) == 0 and len(rows) < 4:
                rows.append((truth, splat, colour))
        large = held_out[0].intrinsics.scaled(MAPPER_SIZE[0] / args.width)
        render_large_ms = [_render(session, f, large).render_ms for f in held_out[:5]]
        mapper_beside_fps = _mapper_fps(session, world, stream_to=ROBOT)
        final = _status(session)
    picture = Path(args.out or "out/bench-splat") / "splat.png"
    if args.out != "":
        _picture(rows, picture)
    result = {
        "world": args.world,
        "resolution": f"{args.width}x{args.height}",
        "frames_trained": len(training),
        "views_held_out": len(held_out),
        "refine_s": args.refine_s,
        "splat_psnr_db": round(float(np.mean(splat_psnr)), 2),
        "tsdf_psnr_db": round(float(np.mean(tsdf_psnr)), 2),
        "splat_ssim": round(float(np.mean(splat_ssim)), 3),
        "tsdf_ssim": round(float(np.mean(tsdf_ssim)), 3),
        "gaussians": status["gaussians"],
        "keyframes": status["keyframes"],
        "keyframes_dropped": status["keyframes_dropped"],
        "iterations": status["iterations"],
        "step_ms": status["step_ms"],
        "render_ms": round(float(np.median(render_ms)), 1),
        "render_ms_640x480": round(float(np.median(render_large_ms)), 1),
        "backend": status["backend"],
        "cpu_share_while_streaming": status["cpu_share_while_streaming"],
        "device": status["device"],
        "splatter_peak_rss_mb": final["peak_rss_mb"],
        "mapper_fps_640x480_alone": round(mapper_alone_fps, 1),
        "mapper_fps_640x480_publishing_unheard": round(mapper_publishing_fps, 1),
        "mapper_fps_640x480_beside_splatter": round(mapper_beside_fps, 1),
    }
    gain = result["splat_psnr_db"] - result["tsdf_psnr_db"]
    print(f"splat benchmark: world {args.world} (textured), {len(training)} frames streamed at {args.rate_hz} Hz, "
          f"every {HELD_OUT_EVERY}th of {len(frames)} held out, then {args.refine_s:.0f} s of refinement; "
          f"{status['backend']} backend on {status['device']}, this machine; the splatter works "
          f"{status['cpu_share_while_streaming']:g} of the time while frames arrive")  # fmt: skip
    print(f"  held-out PSNR  splat {result['splat_psnr_db']:6.2f} dB   TSDF colour {result['tsdf_psnr_db']:6.2f} dB   "
          f"({gain:+.2f} dB)")  # fmt: skip
    print(f"  held-out SSIM  splat {result['splat_ssim']:6.3f}      TSDF colour {result['tsdf_ssim']:6.3f}")
    print(f"  splat          {result['gaussians']} Gaussians, {result['keyframes']} keyframes "
          f"({result['keyframes_dropped']} dropped), {result['iterations']} steps, "
          f"{result['step_ms']} ms each")  # fmt: skip
    print(f"  render         {result['render_ms']} ms at {args.width}x{args.height}, "
          f"{result['render_ms_640x480']} ms at 640x480 (median, inside the splatter)")  # fmt: skip
    print(f"  splatter       peak RSS {result['splatter_peak_rss_mb']} MB, {args.threads} torch threads")
    print(f"  mapper         {result['mapper_fps_640x480_alone']} frames/s RGB-D at 640x480 alone, "
          f"{result['mapper_fps_640x480_publishing_unheard']} while this process streams them to a robot nobody hears, "
          f"{result['mapper_fps_640x480_beside_splatter']} beside the splatter on the same live stream")  # fmt: skip
    if args.out != "":
        print(f"  picture        {picture}")
    if args.json:
        print(json.dumps(result))
    return result
