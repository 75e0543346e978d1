"""`liftnav bench scale`: what grows with the work, on floor-scale worlds and a fleet.

Per world, one table row: the mapper's own code on the world's frames at 640 x 480 (`liftnav bench
mapper`'s RGB-D pass, in a process of its own: frames/s, frames over 100 ms on the integration
path, planning-grid updates p50 / p95, the mapper's peak RSS, the full map a late joiner gets, and
how long its query over the bus takes while the frames stream) and the `fast` planner on
start/goal pairs across the floor (`liftnav bench planner`'s Scenario A: plan p50 / p95 / max,
timeouts, fallbacks, GT success). Then the fleet (benchmarks/fleet.py) and
the planner replicas on the last world's map (benchmarks/replicas.py).
"""

import argparse
import json
from pathlib import Path

import numpy as np

from benchmarks import mapper as mapper_bench
from benchmarks import planner as planner_bench
from benchmarks.fleet import print_fleet, run_fleet
from benchmarks.outputs import add_outputs
from benchmarks.planner_tables import summarise
from benchmarks.replicas import print_replicas, run_replicas
from liftnav_tools.sim.worlds import build_world
from services.planner.grid import GridParams


def _mapper_row(world: str) -> dict:
    frames = build_world(world).camera_frames
    args = argparse.Namespace(world=world, frames=frames, width=640, height=480, voxel_size=0.02)
    figures = mapper_bench.measure_in_own_process(args, True)
    return {
        "frames": figures["frames"],
        "fps": round(figures["fps"], 1),
        "frames_over_100ms": figures["frames_over_100ms"],
        "frame_ms_max": round(figures["frame_ms_max"], 1),
        "grid_update_ms_p50_p95": figures["grid_update_ms_p50_p95"],
        "mapper_peak_rss_mb": round(figures["mapper_peak_rss_mb"], 1),
        "blocks": f"{figures['active_blocks']} of {figures['block_capacity']}",
        "full_map_mb": round(figures["full_map_mb"], 2),
        "full_map_ms": round(figures["full_map_ms"], 1),
        "late_joiner_ms_p50_max": mapper_bench.joiner_p50_max(figures["late_joiner_ms"]),
        "fused_depth_ms": round(figures["raycast_ms_stride2"], 1),  # the service's default: a ray per 2 x 2 pixels
    }


def _planner_row(world: str, args) -> tuple[dict, dict]:
    planner_args = argparse.Namespace(
        pairs=args.pairs,
        seed=0,
        min_pair_distance_m=args.min_pair_distance_m,
        repeats=1,
        budget=5.0,
        frames=None,
        out=str(Path(args.out) / "planner") if args.out else "",
    )
    outcomes, info = planner_bench.run_world(world, planner_args, ["fast"], ["A"])
    times_ms = [1000 * o.times_s[-1] for o in outcomes]
    summary = summarise(outcomes, GridParams().robot_radius_m)
    return {
        "pairs": len(outcomes),
        "plan_ms_p50_p95_max": [round(float(np.percentile(times_ms, q)), 1) for q in (50, 95, 100)],
        "timeouts": sum(o.reason == "timeout" for o in outcomes),
        "failures": sum(o.path is None for o in outcomes),
        "fallbacks": sum(o.path is not None and o.path.fallback_reason is not None for o in outcomes),
        "success_gt_pct": round(summary["success_gt_pct"], 1),
        "mean_path_m": round(float(np.mean([o.path.le_length_m for o in outcomes if o.path is not None])), 1),
    }, info


def add_arguments(parser) -> None:
    """`liftnav bench scale`'s arguments."""
    parser.add_argument("--worlds", default="procedural-floor:1:20x15,procedural-floor:2:30x20", help="comma-separated")
    parser.add_argument("--pairs", type=int, default=20, help="start/goal pairs per world")
    parser.add_argument("--min-pair-distance-m", type=float, default=20.0, help="pairs this far apart at least")
    parser.add_argument("--fleet-robots", type=int, default=5, help="robots of the fleet, their own worlds (0: none)")
    parser.add_argument("--fleet-rate-hz", type=float, default=5.0, help="each robot's RGB-D rate")
    parser.add_argument("--fleet-s", type=float, default=60.0, help="seconds the fleet streams")
    parser.add_argument("--replica-robots", type=int, default=4, help="robots sharing the planners (0: no replicas)")
    parser.add_argument("--replica-queries", type=int, default=10, help="plan queries per robot, per planner count")
    parser.add_argument(
        "--planner-only",
        action="store_true",
        help="the planner's pairs only: no mapper pass (the grid is still mapped from the frames), fleet or replicas",
    )
    add_outputs(parser, "scale", "the planner's pictures", "also print the figures as one JSON object, last line")


def run(args) -> dict:
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()]
    rows, last_info = {}, None
    for world in worlds:
        row = {}
        if not args.planner_only:
            print(f"scale: {world}: the mapper's pass", flush=True)
            row = _mapper_row(world)
        print(f"scale: {world}: the planner's pairs", flush=True)
        planner_row, last_info = _planner_row(world, args)
        rows[world] = row | planner_row
    result = {"worlds": rows}
    if args.fleet_robots and not args.planner_only:
        print(f"scale: a fleet of {args.fleet_robots} robots at {args.fleet_rate_hz} Hz", flush=True)
        result["fleet"] = run_fleet(
            robots=args.fleet_robots, rate_hz=args.fleet_rate_hz, stream_s=args.fleet_s, log_dir=Path(args.log_dir)
        )
    if args.replica_robots and last_info is not None and not args.planner_only:
        print(f"scale: planner replicas on {worlds[-1]}'s map", flush=True)
        grid = last_info.pop("mapped_grid")
        pairs = [(q.start_world_m, q.goal_world_m) for q in last_info["queries"]]
        result["replicas"] = {
            str(k): v
            for k, v in run_replicas(
                grid, pairs, robots=args.replica_robots, shards=(1, 2), queries_per_robot=args.replica_queries,
                log_dir=Path(args.log_dir),
            ).items()
        }  # fmt: skip
    _print(result, args)
    if args.json:
        print(json.dumps(result))
    return result


def _print(result: dict, args) -> None:
    if args.planner_only:
        print("scale benchmark, this machine: the planner's pairs only (plans by the fast profile)")
        print("| world | pairs | mean path | plan p50 / p95 / max | timeouts, failures, fallbacks | GT success |")
        print("|---|---|---|---|---|---|")
        for world, r in result["worlds"].items():
            plan = " / ".join(f"{v:.0f}" for v in r["plan_ms_p50_p95_max"])
            print(
                f"| {world} | {r['pairs']} | {r['mean_path_m']} m | {plan} ms | "
                f"{r['timeouts']}, {r['failures']}, {r['fallbacks']} | {r['success_gt_pct']} % |"
            )
        return
    print("scale benchmark, this machine (640 x 480, 2 cm voxels; plans by the fast profile)")
    print(
        "| world | frames | RGB-D fps | frames > 100 ms (max) | grid update p50 / p95 | fused depth | "
        "mapper peak RSS | full map | late joiner p50 / max | plan p50 / p95 / max | timeouts, fallbacks | GT success |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for world, r in result["worlds"].items():
        p50, p95 = r["grid_update_ms_p50_p95"] or (float("nan"), float("nan"))
        plan = " / ".join(f"{v:.0f}" for v in r["plan_ms_p50_p95_max"])
        asked = r["late_joiner_ms_p50_max"]
        joined = " / ".join(f"{v:.0f}" for v in asked) + " ms" if asked else "none asked"
        print(
            f"| {world} | {r['frames']} | {r['fps']} | {r['frames_over_100ms']} ({r['frame_ms_max']:.0f} ms) | "
            f"{p50 / 1000:.2f} / {p95 / 1000:.2f} s | {r['fused_depth_ms']:.0f} ms | "
            f"{r['mapper_peak_rss_mb'] / 1000:.2f} GB | "
            f"{r['full_map_mb']} MB, {r['full_map_ms']:.0f} ms | {joined} | {plan} ms | "
            f"{r['timeouts']}, {r['fallbacks']} | "
            f"{r['success_gt_pct']} % of {r['pairs']} |"
        )
    if "fleet" in result:
        print_fleet(result["fleet"])
    if "replicas" in result:
        print_replicas({int(k): v for k, v in result["replicas"].items()}, args.replica_robots)
