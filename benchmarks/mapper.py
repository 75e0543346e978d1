"""`liftnav bench mapper`: the mapper's own code on a rendered world, timed stage by stage.

Frames are rendered (cached), encoded as the bus carries them, and fed to a MapperService in a
process of its own per pass (depth only, then RGB-D: each pass's peak RSS is its own), whose
publications go out on a real Zenoh session; a subscriber on the same session counts the bytes.
Map slices are published at the rate a 30 frames/s sensor with the default 2 Hz setting would
see (every 15th frame). In the RGB-D pass a late joiner, a second session connected over TCP,
asks for the full map after a second and every 4 s after while the frames stream, and the
mapper answers between two frames as its service loop does. Fused depth is timed separately (on
request)."""

import concurrent.futures
import itertools
import json
import multiprocessing
import queue
import resource
import threading
import time

import numpy as np
import open3d as o3d
from tqdm import tqdm

from liftnav import keys
from liftnav.bus import ZenohSettings, open_session
from liftnav.messages import MapSlices, RGBDFrame
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import frame_message
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import free_tcp_ports
from services.mapper.accuracy import surface_coverage, tsdf_errors_m
from services.mapper.service import MapperService
from services.mapper.settings import MapperSettings

ROBOT = "bench"
SENSOR_RATE_HZ = 30.0
SLICES_EVERY_N_FRAMES = 15  # 2 Hz at 30 frames/s
LATE_JOINER_FIRST_S, LATE_JOINER_EVERY_S = 1.0, 4.0  # the joiner's first query, then one every 4 s


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def settings_for(world, voxel_size_m: float, *, integrate_color: bool) -> MapperSettings:
    lo, hi = world.bounds_m()
    return MapperSettings(
        robot_id=ROBOT,
        voxel_size_m=voxel_size_m,
        integrate_color=integrate_color,
        bounds_min_m=tuple(float(v) - 0.4 for v in lo),
        bounds_max_m=tuple(float(v) + 0.4 for v in hi),
        fused_depth_every_n=10**9,
    )


def late_joiner(session, stop: threading.Event, replies_ms: list[float]) -> None:
    """Asks for the bench robot's full map every LATE_JOINER_EVERY_S until stopped, as a planner
    that joins late does (MapFollower.fetch_full): each reply's milliseconds until decoded."""
    delay_s = LATE_JOINER_FIRST_S
    while not stop.wait(delay_s):
        delay_s = LATE_JOINER_EVERY_S
        started = time.perf_counter()
        for reply in session.get(keys.map_slices(ROBOT), timeout=30.0):
            if reply.ok is not None and MapSlices.decode(reply.ok.payload.to_bytes()).full:
                replies_ms.append((time.perf_counter() - started) * 1000)


def run_pass(
    session, payloads: list[bytes], settings: MapperSettings, label: str, joiner=None
) -> tuple[MapperService, dict]:
    """Frames through the service as on the bus: decoded on another thread (the subscriber's),
    integrated on this one, slices published every SLICES_EVERY_N_FRAMES frames; with a joiner
    session, its full-map queries answered between frames."""
    service = MapperService(settings, session)
    service.declare_publishers()
    queries: queue.Queue = queue.Queue()
    queryable = session.declare_queryable(keys.map_slices(ROBOT), queries.put)
    joined_ms: list[float] = []
    stop_joiner = threading.Event()
    joining = threading.Thread(target=late_joiner, args=(joiner, stop_joiner, joined_ms), daemon=True)
    if joiner is not None:
        joining.start()
    prepared: queue.Queue = queue.Queue(maxsize=settings.frame_queue)

    def answer_waiting_queries() -> None:  # between two frames, as the service's loop does
        while not queries.empty():
            service._answer_slices(queries.get_nowait())

    def decode_all() -> None:
        for payload in payloads:
            with service.timer.stage("decode_message"):
                frame = RGBDFrame.decode(payload)
            prepared.put(service.prepare(frame))
        prepared.put(None)

    started = time.perf_counter()
    decoder = threading.Thread(target=decode_all, daemon=True)
    decoder.start()
    frame_ms = []  # each frame's time on the integration path: a block-store rehash shows here
    with tqdm(total=len(payloads), desc=label, unit="frame", leave=False) as bar:
        for i in itertools.count():
            item = prepared.get()
            if item is None:
                break
            frame_started = time.perf_counter()
            service.handle_frame(item)
            service.apply_clears()  # as the service's loop does after a frame
            frame_ms.append((time.perf_counter() - frame_started) * 1000)
            answer_waiting_queries()
            if (i + 1) % SLICES_EVERY_N_FRAMES == 0:
                service.publish_changes()
            bar.update()
    stop_joiner.set()
    while joining.is_alive():  # a query asked as the stream ended is answered too
        answer_waiting_queries()
        joining.join(0.05)
    queryable.undeclare()
    service._sync()
    wall_s = time.perf_counter() - started
    decoder.join()
    service.close()
    return service, {
        "fps": len(payloads) / wall_s,
        "wall_s": wall_s,
        "late_joiner_ms": joined_ms,
        "stage_ms": service.timer.mean_ms(),
        "bytes_published": service.bytes_published,
        "frame_ms": np.asarray(frame_ms),
    }


def measure_pass(args, integrate_color: bool) -> dict:
    """One pass over the world's frames in this process, and what the bench reports of it (run in
    a process of its own per pass, so that each pass's peak RSS is its own)."""
    world = build_world(args.world)
    dataset_dir = rendered_world(world, n_frames=args.frames, width_px=args.width, height_px=args.height)
    period_ns = int(1e9 / SENSOR_RATE_HZ)  # stamps as a 30 frames/s camera would give them
    payloads = [frame_message(f, ROBOT, i * period_ns).encode() for i, f in enumerate(open_dataset(dataset_dir))]
    payload_mb = sum(len(p) for p in payloads) / 1e6
    endpoint = f"tcp/127.0.0.1:{free_tcp_ports(1)[0]}"
    session = open_session(ZenohSettings(mode="peer", listen=[endpoint]))
    joiner = open_session(ZenohSettings(mode="peer", connect=[endpoint])) if integrate_color else None
    received = {"bytes": 0}
    subscriber = session.declare_subscriber(
        f"{keys.PREFIX}/{ROBOT}/**", lambda s: received.__setitem__("bytes", received["bytes"] + len(s.payload))
    )
    label = "RGB-D" if integrate_color else "depth only"
    try:
        service, figures = run_pass(
            session, payloads, settings_for(world, args.voxel_size, integrate_color=integrate_color), label, joiner
        )
        del payloads
        peak_mb = peak_rss_mb()
        result = {
            "fps": figures["fps"],
            "stage_ms": figures["stage_ms"],
            "bus_bytes_per_s": received["bytes"] / figures["wall_s"],
            "peak_rss_mb": peak_mb,
            "frames_held_mb": payload_mb,
            "mapper_peak_rss_mb": peak_mb - payload_mb,  # the process's, less the frames it holds to feed itself
        }
        if not integrate_color:
            return result
        grid_ms = service.timer.samples_ms("slicing")  # fused blocks folded into the grid, its distance field, slices
        raycast_ms: dict[int, float] = {}
        for stride_px in (1, 2):
            service.timer.clear("raycast")
            for frame_id in list(service.recent)[-20:]:
                service.fused_depth(frame_id, stride_px=stride_px)
            raycast_ms[stride_px] = float(np.median(service.timer.samples_ms("raycast")))
        started = time.perf_counter()
        crop = service.mapper.grid.known_box()
        full_map = service._map_message(crop, crop, full=True).encode()  # what a late joiner's query gets
        full_map_ms = (time.perf_counter() - started) * 1000
    finally:
        subscriber.undeclare()
        if joiner is not None:
            joiner.close()
        session.close()
    mesh = o3d.io.read_triangle_mesh(str(dataset_dir / "mesh.ply"))
    voxel = args.voxel_size
    tsdf = service.mapper.tsdf
    errors = tsdf_errors_m(tsdf, mesh, band_m=tsdf.params.trunc_voxel_multiplier * voxel)
    world_lo, world_hi = world.bounds_m()
    frame_ms = figures["frame_ms"]
    return result | {
        "frames": len(frame_ms),
        "raycast_ms": raycast_ms[1],
        "raycast_ms_stride2": raycast_ms[2],
        "active_blocks": tsdf.active_block_count(),
        "block_capacity": tsdf.capacity_blocks(),
        "frame_ms_p99": float(np.percentile(frame_ms, 99)),
        "frame_ms_max": float(frame_ms.max()),
        "frames_over_100ms": int(np.count_nonzero(frame_ms > 100)),
        "grid_updates": len(grid_ms),
        "grid_update_ms_p50_p95": [round(float(np.percentile(grid_ms, q)), 1) for q in (50, 95)] if grid_ms else None,
        "full_map_ms": full_map_ms,
        "full_map_mb": len(full_map) / 1e6,
        "late_joiner_ms": figures["late_joiner_ms"],
        "tsdf_err_median_m": float(np.median(errors)),
        "tsdf_err_p90_m": float(np.percentile(errors, 90)),
        "surface_coverage": surface_coverage(
            tsdf, mesh, tolerance_m=2 * voxel, region_min_m=world_lo - 0.01, region_max_m=world_hi + 0.01
        ),
    }


def joiner_p50_max(replies_ms: list[float]) -> list[float] | None:
    if not replies_ms:
        return None
    return [round(float(np.percentile(replies_ms, 50)), 1), round(float(max(replies_ms)), 1)]


def measure_in_own_process(args, integrate_color: bool) -> dict:
    """measure_pass in a fresh process, so that its peak RSS is that pass's; the world is built
    and rendered (or found in the cache) here first, so a bad name fails and a render shows its
    progress before any process starts."""
    rendered_world(build_world(args.world), n_frames=args.frames, width_px=args.width, height_px=args.height)
    spawn = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=1, mp_context=spawn) as pool:
        return pool.submit(measure_pass, args, integrate_color).result()


def add_arguments(parser) -> None:
    """`liftnav bench mapper`'s arguments."""
    parser.add_argument("--world", default="demo")
    parser.add_argument("--frames", type=int, default=150)
    parser.add_argument("--voxel-size", type=float, default=0.02)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def run(args) -> dict:
    depth_only = measure_in_own_process(args, False)
    rgbd = measure_in_own_process(args, True)
    voxel = args.voxel_size
    result = {
        "world": args.world,
        "frames": rgbd["frames"],
        "resolution": f"{args.width}x{args.height}",
        "voxel_size_m": voxel,
        "fps": round(rgbd["fps"], 1),
        "fps_depth_only": round(depth_only["fps"], 1),
        "stage_ms": {k: round(v, 2) for k, v in rgbd["stage_ms"].items()},
        "stage_ms_depth_only": {k: round(v, 2) for k, v in depth_only["stage_ms"].items()},
        "raycast_ms": round(rgbd["raycast_ms"], 1),
        "raycast_ms_stride2": round(rgbd["raycast_ms_stride2"], 1),
        "peak_rss_mb": round(rgbd["peak_rss_mb"], 1),
        "frames_held_mb": round(rgbd["frames_held_mb"], 1),
        "mapper_peak_rss_mb": round(rgbd["mapper_peak_rss_mb"], 1),
        "peak_rss_mb_depth_only": round(depth_only["peak_rss_mb"], 1),
        "bus_bytes_per_s": round(rgbd["bus_bytes_per_s"]),
        **{k: rgbd[k] for k in ("active_blocks", "block_capacity", "frames_over_100ms", "grid_updates")},
        "frame_ms_p99": round(rgbd["frame_ms_p99"], 1),
        "frame_ms_max": round(rgbd["frame_ms_max"], 1),
        "grid_update_ms_p50_p95": rgbd["grid_update_ms_p50_p95"],
        "full_map_ms": round(rgbd["full_map_ms"], 1),
        "full_map_mb": round(rgbd["full_map_mb"], 2),
        "late_joiner_ms_p50_max": joiner_p50_max(rgbd["late_joiner_ms"]),
        "late_joiner_queries": len(rgbd["late_joiner_ms"]),
        "tsdf_err_median_m": round(rgbd["tsdf_err_median_m"], 4),
        "tsdf_err_p90_m": round(rgbd["tsdf_err_p90_m"], 4),
        "surface_coverage": round(rgbd["surface_coverage"], 3),
    }
    print(
        f"mapper benchmark: world {args.world}, {result['frames']} frames at {args.width}x{args.height}, "
        f"voxel {voxel} m, this machine"
    )
    print(f"  RGB-D       {result['fps']:7.1f} frames/s   stages (ms/frame): {result['stage_ms']}")
    print(
        f"  depth only  {result['fps_depth_only']:7.1f} frames/s   stages (ms/frame): {result['stage_ms_depth_only']}"
    )
    print(
        f"  fused depth {result['raycast_ms']:7.1f} ms per {args.width}x{args.height} raycast, "
        f"{result['raycast_ms_stride2']:.1f} ms with a ray per 2 x 2 pixels (MAPPER_FUSED_DEPTH_STRIDE_PX=2), "
        f"median of 20"
    )
    print(f"  per frame   p99 {result['frame_ms_p99']} ms, max {result['frame_ms_max']} ms on the integration path, "
          f"{result['frames_over_100ms']} frames over 100 ms; {result['grid_updates']} grid updates, p50 / p95 "
          f"{result['grid_update_ms_p50_p95']} ms")  # fmt: skip
    print(f"  full map    {result['full_map_ms']:7.1f} ms to build and encode the late joiner's reply "
          f"({result['full_map_mb']} MB); over the bus while streaming p50 / max "
          f"{result['late_joiner_ms_p50_max']} ms, {result['late_joiner_queries']} queries")  # fmt: skip
    print(f"  peak RSS    {result['mapper_peak_rss_mb']:7.1f} MB the mapper: the RGB-D pass's process peaked at "
          f"{result['peak_rss_mb']} MB holding {result['frames_held_mb']} MB of encoded frames to feed it "
          f"({result['active_blocks']} TSDF blocks of {result['block_capacity']} presized; depth-only pass "
          f"{result['peak_rss_mb_depth_only']} MB)")  # fmt: skip
    print(f"  bus         {result['bus_bytes_per_s'] / 1e6:7.2f} MB/s published (fused depth excluded)")
    print(
        f"  accuracy    |TSDF - true SDF| median {result['tsdf_err_median_m']} m, p90 {result['tsdf_err_p90_m']} m "
        f"(half a voxel: {voxel / 2} m); surface coverage {result['surface_coverage']:.1%} of the room's inside"
    )
    if args.json:
        print(json.dumps(result))
    return result
