"""`liftnav bench drift`: rendered worlds mapped and lifted from poses that drift (0, 1, 2, 5 %
of the distance, liftnav_tools/sim/pose_drift.py), each with the loop closures' corrections
followed (the map fused again from its keyframes, the observations moved, as the services do)
and ignored, side by side (benchmarks/pipeline.py runs the services' code in one process).

Per run:
- **map**: the share of occupied planning cells within 5 cm of the room's surfaces (the GT
  mesh), and of ghost cells (0.1 m or more from every surface: a wall drawn twice, a doorway
  closed);
- **objects**: lifted instances matched to the ground truth (benchmarks/lifting.py), precision,
  recall and the median centroid error;
- **plans**: the same start/goal pairs for every run (planner benchmark Scenario A, drawn on the
  0 % run's map), planned on each run's map with the `fast` profile; GT success when the plan
  keeps the robot radius from the GT mesh;
- **corrections**: how many, and how long each took to follow (map and registry).
"""

import json
import time
from pathlib import Path

import numpy as np

from benchmarks.lifting import match
from benchmarks.pipeline import perceive
from benchmarks.planner_queries import free_points, scenario_a
from benchmarks.slice_panels import slice_panel, write_row
from liftnav.messages import MapSlices
from liftnav.polyline import resample
from liftnav.robot_description import RobotFleet
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.sim.pose_drift import DriftParams
from liftnav_tools.sim.worlds import build_world
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlanFailure, PlannerParams, plan_path

SLICE_Z_M = 1.0  # the pictures' slice
ON_SURFACE_M = 0.05
GHOST_M = 0.1
PLAN_BUDGET_S = 5.0


def add_arguments(parser) -> None:
    parser.add_argument("--worlds", default="demo,two_rooms,hall", help="comma-separated worlds (their paths loop)")
    parser.add_argument("--levels", default="0,1,2,5", help="comma-separated drift levels, %% of the distance")
    parser.add_argument("--seed", type=int, default=0, help="the drift's seed")
    parser.add_argument("--pairs", type=int, default=10, help="start/goal pairs planned on each run's map")
    parser.add_argument("--out", default="out/bench-drift", help="a picture per world ('' for none)")
    parser.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")


def _map_figures(mapper, surface: SurfaceDistance) -> dict:
    grid = mapper.grid
    cells = np.argwhere(grid.states == MapSlices.OCCUPIED)
    distance_m = surface(grid.origin_m + (cells + 0.5) * grid.cell_size_m)
    return {"occupied_cells": len(cells), "on_surface": float(np.mean(distance_m <= ON_SURFACE_M)),
            "ghosts": float(np.mean(distance_m >= GHOST_M))}  # fmt: skip


def _object_figures(registry, truth: list[dict], true_run: dict[int, np.ndarray] | None) -> dict:
    """Precision, recall and centroid errors against the GT; and how far each object lies from
    where the true-pose run lifted it (what the drift did, apart from the lifting's own error:
    one outlier box can move a table's centroid 0.2 m in either run)."""
    instances = registry.instances()
    pairs = match(instances, truth)
    errors_m = [float(np.linalg.norm(np.asarray(i.centroid_world_m) - np.asarray(o["centroid"]))) for i, o in pairs]
    shifts_m = [float(np.linalg.norm(np.asarray(i.centroid_world_m) - true_run[o["id"]])) for i, o in pairs
                if true_run is not None and o["id"] in true_run]  # fmt: skip
    return {"instances": len(instances), "gt_objects": len(truth),
            "precision": len(pairs) / max(len(instances), 1), "recall": len(pairs) / max(len(truth), 1),
            "centroid_err_median_m": float(np.median(errors_m)) if errors_m else float("nan"),
            "centroid_err_mean_m": float(np.mean(errors_m)) if errors_m else float("nan"),
            "shift_from_true_median_m": float(np.median(shifts_m)) if shifts_m else 0.0,
            "by_gt_id": {o["id"]: np.asarray(i.centroid_world_m).tolist() for i, o in pairs}}  # fmt: skip


def _grid(mapper) -> InflatedGrid:
    mapped = mapper.grid
    distance_m = np.round(mapped.distance_m * 1000.0) / 1000.0  # as MapSlices carries it
    return InflatedGrid(mapped.states, distance_m, mapped.origin_m, mapped.cell_size_m, GridParams())


def _plan_figures(mapper, queries, surface: SurfaceDistance, radius_m: float) -> dict:
    grid, succeeded, reasons = _grid(mapper), 0, {}
    for query in queries:
        try:
            path = plan_path(grid, query.start_world_m, query.goal_world_m, params=PlannerParams(profile="fast"),
                             deadline_s=time.monotonic() + PLAN_BUDGET_S)  # fmt: skip
        except PlanFailure as failure:
            reasons[failure.reason] = reasons.get(failure.reason, 0) + 1
            continue
        clearance_m = float(surface(resample(path.points_world_m, 0.01)).min())
        if clearance_m >= radius_m:
            succeeded += 1
        else:
            reasons["gt_collision"] = reasons.get("gt_collision", 0) + 1
    return {"plans": len(queries), "gt_success_pct": 100.0 * succeeded / max(len(queries), 1), "failures": reasons}


def run_world(name: str, levels: list[float], args) -> list[dict]:
    world = build_world(name)
    dataset_dir = rendered_world(world)
    vertices, triangles, _ = world.mesh_arrays()
    surface = SurfaceDistance(vertices, triangles)
    radius_m = RobotFleet().common().radius_m
    runs, queries, true_run = [], None, None
    for level in sorted(set([0.0, *levels])):
        for follow in (True,) if level == 0 else (True, False):
            mode = "corrected" if follow else "ignored"
            drift = None if level == 0 else DriftParams(percent=level, seed=args.seed)
            started = time.perf_counter()
            perception = perceive(dataset_dir, bounds_m=world.bounds_m(), lift=True, drift=drift,
                                  follow_corrections=follow, label=f"{name} {level:g} % {mode}")  # fmt: skip
            wall_s = time.perf_counter() - started
            if queries is None:  # the 0 % run's map: the same pairs for every run
                lo, hi = world.bounds_m()
                points = free_points(_grid(perception.mapper), surface, (lo[2] + 0.3, hi[2] - 0.4))
                queries = scenario_a(points, surface, n_pairs=args.pairs, seed=args.seed, robot_radius_m=radius_m,
                                     min_distance_m=2.0)  # fmt: skip
            runs.append({
                "world": name, "drift_pct": level, "mode": "true poses" if level == 0 else mode,
                "closures": perception.closures, "corrections_s": [round(s, 3) for s in perception.corrections_s],
                "keyframes": perception.keyframes, "keyframe_mb": round(perception.keyframe_bytes / 1e6, 2),
                "map": _map_figures(perception.mapper, surface),
                "objects": _object_figures(perception.registry, perception.truth, true_run),
                "plans": _plan_figures(perception.mapper, queries, surface, radius_m),
                "wall_s": round(wall_s, 1),
                "_mapper": perception.mapper,
            })  # fmt: skip
            if true_run is None:
                true_run = {k: np.asarray(v) for k, v in runs[-1]["objects"]["by_gt_id"].items()}
    if args.out:
        worst = max(levels, default=0.0)
        chosen = [r for r in runs if r["drift_pct"] in (0.0, worst)]
        path = Path(args.out) / f"{name}.png"
        _picture(chosen, surface, path)
        print(f"  picture: {path}")
    for r in runs:
        del r["_mapper"]
    return runs


def _picture(runs: list[dict], surface: SurfaceDistance, out_path: Path) -> None:
    """The slice at SLICE_Z_M of each run's map: occupied cells on the room's surfaces black,
    ghosts (GHOST_M or more off every surface) red, the rest of the occupied ones orange."""
    panels = []
    for r in runs:
        grid = r["_mapper"].grid
        k = int(np.clip((SLICE_Z_M - grid.origin_m[2]) / grid.cell_size_m, 0, grid.states.shape[2] - 1))
        states = grid.states[:, :, k]
        image = np.full((*states.shape, 3), 150, np.uint8)
        image[states == MapSlices.FREE] = 255
        cells = np.argwhere(states == MapSlices.OCCUPIED)
        if len(cells):
            centres = grid.origin_m + (np.column_stack([cells, np.full(len(cells), k)]) + 0.5) * grid.cell_size_m
            off_m = surface(centres)
            colours = np.where((off_m >= GHOST_M)[:, None], [0, 0, 230], np.where((off_m <= ON_SURFACE_M)[:, None],
                               [30, 30, 30], [0, 140, 255]))  # fmt: skip  # BGR
            image[cells[:, 0], cells[:, 1]] = colours
        title = f"{r['drift_pct']:g} % {r['mode']}: {r['map']['on_surface']:.3f} on surface"
        panels.append(slice_panel(image, title, 3))
    write_row(panels, out_path)


def _print(runs: list[dict]) -> None:
    print(f"{'world':10} {'drift':>5} {'mode':10} {'on surface':>10} {'ghosts':>7} {'objects P/R':>11} "
          f"{'centroid err m (med/mean)':>25} {'off true run m':>14} {'GT success':>10} {'closures':>8} "
          f"{'correction s':>12} {'keyframes (MB)':>14}")  # fmt: skip
    for r in runs:
        m, o, p = r["map"], r["objects"], r["plans"]
        took = f"{max(r['corrections_s']):.2f}" if r["corrections_s"] else "-"
        print(f"{r['world']:10} {r['drift_pct']:4g}% {r['mode']:10} {m['on_surface']:10.3f} {m['ghosts']:7.3f} "
              f"{o['precision']:5.2f}/{o['recall']:4.2f} "
              f"{o['centroid_err_median_m']:12.3f} / {o['centroid_err_mean_m']:.3f} "
              f"{o['shift_from_true_median_m']:14.3f} "
              f"{p['gt_success_pct']:9.0f}% {r['closures']:8d} {took:>12} "
              f"{r['keyframes']:6d} ({r['keyframe_mb']:.1f})")  # fmt: skip


def run(args) -> list[dict]:
    levels = [float(v) for v in args.levels.split(",") if v.strip()]
    if any(not 0 <= v <= 50 for v in levels):
        raise ValueError(f"--levels must be 0 to 50 % of the distance, not {args.levels}")
    runs = [r for name in args.worlds.split(",") if name.strip() for r in run_world(name.strip(), levels, args)]
    _print(runs)
    if args.json:
        print(json.dumps(runs))
    return runs
