"""`liftnav bench planner`: the paper's planner benchmark (docs/architecture.md "Evaluation", paper IV,
Tables I and II) on the built-in and procedural worlds, every profile side by side.

Each world is rendered, fused by the mapper's code and, for Scenario B, run through the sim
detector and the lifter (benchmarks/pipeline.py); the planner plans on the mapped grid (its
distance field quantised to millimetres as MapSlices carries it); the GT mesh only judges.
Per-map-version work (the grid, its connected regions) is done once per world and reported
apart, as the planner service does it once per map version. Jerk figures are compared at a
common time parameterisation: per query, every profile's spline runs in the longest of their
own minimum durations (timing.py), so each still respects v_max and a_max and the figures
compare shapes at equal time.
"""

import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchmarks.pipeline import perceive
from benchmarks.planner_figures import draw_world_trajectories
from benchmarks.planner_queries import Outcome, Query, free_points, scenario_a, scenario_b, scenario_c
from benchmarks.planner_tables import summarise, write_queries, write_tables
from liftnav.messages import MapSlices
from liftnav.polyline import resample
from liftnav.robot_description import RobotFleet
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.cache import rendered_world
from liftnav_tools.sim.stations import survey
from liftnav_tools.sim.worlds import WORLDS, build_world
from services.planner.adam import configure_torch
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlanFailure, PlannedPath, PlannerParams, plan_path, warm_up
from services.planner.spline_optimizer import FAST


def _plan_once(grid, query: Query, params: PlannerParams, budget_s: float) -> tuple[float, PlannedPath | None, str]:
    started = time.perf_counter()
    try:
        path = plan_path(
            grid,
            query.start_world_m,
            query.goal_world_m,
            params=params,
            goal_box_world_m=query.goal_box_world_m,
            deadline_s=time.monotonic() + budget_s,
        )
        return time.perf_counter() - started, path, ""
    except PlanFailure as failure:
        return time.perf_counter() - started, None, failure.reason


def prepare_world(name: str, *, lift: bool, frames: int | None):
    world = build_world(name)
    dataset_dir = rendered_world(world, n_frames=frames)
    perception = perceive(dataset_dir, bounds_m=world.bounds_m(), lift=lift, label=f"mapping {world.name}")
    mapped = perception.mapper.grid
    started = time.perf_counter()
    distance_m = np.round(mapped.distance_m * 1000.0) / 1000.0  # as MapSlices carries it (uint16 mm)
    grid = InflatedGrid(mapped.states, distance_m, mapped.origin_m, mapped.cell_size_m, GridParams())
    grid.prepare_all(FAST.corridor_factor)  # as the planner service does while idle (the fast profile's coarse grid)
    prepare_ms = (time.perf_counter() - started) * 1000
    surface = SurfaceDistance.from_ply(dataset_dir / "mesh.ply")
    return world, perception, grid, surface, prepare_ms


ROOM_OBSERVED = 0.9  # a station's region (a room) counts as observed when the map knows this share of it


def observed_share(world, mapped) -> tuple[float, list[float]]:
    """(the share of the world's free space the mapped grid marks free, the share per camera
    station's region: stations.py surveys them on the GT mesh)."""
    seen = survey(world)
    cells = np.floor((seen.cells_world_m - mapped.origin_m) / mapped.cell_size_m).astype(int)
    inside = np.all((cells >= 0) & (cells < np.asarray(mapped.states.shape)), axis=1)
    known = np.zeros(len(cells), bool)
    known[inside] = mapped.states[tuple(cells[inside].T)] == MapSlices.FREE
    per_region = [float(known[seen.region == i].mean()) for i in range(len(seen.stations)) if (seen.region == i).any()]
    return float(known.mean()), per_region


def run_world(name: str, args, profiles: list[str], scenarios: list[str]) -> tuple[list[Outcome], dict]:
    """Every profile's plans for the world's queries, and what the tables say of the world; the
    mapped grid itself is info["mapped_grid"] (the scale bench serves it to planner processes)."""
    lift = "B" in scenarios or "C" in scenarios
    world, perception, grid, surface, prepare_ms = prepare_world(name, lift=lift, frames=args.frames)
    radius = RobotFleet().common().radius_m
    observed, observed_per_region = observed_share(world, perception.mapper.grid)
    lo, hi = world.bounds_m()
    points = free_points(grid, surface, (lo[2] + 0.3, hi[2] - 0.4))
    queries: list[Query] = []
    pairs = scenario_a(points, surface, n_pairs=args.pairs, seed=args.seed, robot_radius_m=radius,
                       min_distance_m=args.min_pair_distance_m)  # fmt: skip
    if "A" in scenarios:
        queries += pairs
    if "B" in scenarios:
        queries += scenario_b(points, perception.registry.instances(), seed=args.seed)
    if "C" in scenarios:
        start = perception.last_world_from_camera[:3, 3]
        queries += scenario_c(start, pairs, perception.registry.instances())
    outcomes = []
    total = len(queries) * len(profiles) * args.repeats
    with tqdm(total=total, desc=f"planning {name}", unit="plan") as bar:
        for index, query in enumerate(queries):
            for profile in profiles:
                params = PlannerParams(profile=profile)
                runs = [_plan_once(grid, query, params, args.budget) for _ in range(args.repeats)]
                bar.update(args.repeats)
                path, reason = runs[-1][1], runs[-1][2]
                outcome = Outcome(name, profile, query, index, [r[0] for r in runs], path, reason)
                if path is not None:
                    outcome.clearance_m = float(surface(resample(path.points_world_m, 0.01)).min())
                outcomes.append(outcome)
    _common_jerk(outcomes)
    n_a = sum(q.scenario == "A" for q in queries)
    info = {
        "world": name,
        "stations": len(world.camera_stations),
        "observed": observed,
        "observed_per_region": observed_per_region,
        "prepare_ms": prepare_ms,
        "grid_shape": grid.shape,
        "pairs_without_line_of_sight": sum(not q.line_of_sight for q in queries if q.scenario == "A"),
        "pairs": n_a,
        "targets": sorted({q.target for q in queries if q.scenario == "B"}),
        "mapped_grid": perception.mapper.grid,
        "queries": queries,
    }
    if args.out:
        for scenario in scenarios:
            chosen = [o for o in outcomes if o.query.scenario == scenario]
            if chosen:
                draw_world_trajectories(
                    Path(args.out), world, surface, chosen, scenario=scenario, robot_radius_m=radius
                )
    return outcomes, info


def _common_jerk(outcomes: list[Outcome]) -> None:
    by_query: dict[int, list[Outcome]] = {}
    for outcome in outcomes:
        if outcome.path is not None and outcome.path.spline_u is not None:
            by_query.setdefault(outcome.query_index, []).append(outcome)
    for group in by_query.values():
        duration_s = max(o.path.spline_duration_s for o in group)
        for outcome in group:
            jerk = outcome.path.jerk_mps3(duration_s)
            outcome.avg_jerk, outcome.max_jerk = float(jerk.mean()), float(jerk.max())



def add_arguments(parser) -> None:
    """`liftnav bench planner`'s arguments."""
    parser.add_argument(
        "--worlds",
        default=None,
        help="comma-separated; procedural:SEED and procedural-floor:SEED[:WxH] too (default: every built-in world)",
    )
    parser.add_argument("--profiles", default="paper,fast")
    parser.add_argument("--scenario", default="A,B,C", help="A, B, C or a list of them (A,B,C)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--pairs", type=int, default=10, help="Scenario A start/goal pairs per world")
    parser.add_argument(
        "--min-pair-distance-m",
        type=float,
        default=2.0,
        help="Scenario A pairs this far apart at least (20: across a floor)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the start/goal sampling")
    parser.add_argument("--budget", type=float, default=5.0, help="time budget per plan, seconds")
    parser.add_argument("--frames", type=int, default=None, help="frames rendered per world (its default if unset)")
    parser.add_argument("--out", default="out/bench-planner", help="pictures, results.csv and tables.md ('' for none)")
    parser.add_argument("--json", action="store_true", help="also print the summary as one JSON object, last line")


def run(args) -> dict:
    profiles = [p.strip() for p in args.profiles.split(",") if p.strip()]
    scenarios = [s.strip().upper() for s in args.scenario.split(",") if s.strip()]
    worlds = [w.strip() for w in args.worlds.split(",") if w.strip()] if args.worlds else list(WORLDS)
    for name in worlds:
        build_world(name)  # unknown names fail before any work
    if not scenarios or not set(scenarios) <= {"A", "B", "C"}:
        raise ValueError(f"--scenario takes A, B, C or a list of them (A,B,C), not {args.scenario!r}")
    configure_torch(1)
    warm_up(profiles)
    radius = RobotFleet().common().radius_m
    outcomes, infos = [], []
    for name in worlds:
        world_outcomes, info = run_world(name, args, profiles, scenarios)
        outcomes += world_outcomes
        infos.append(info)
    out_dir = Path(args.out) if args.out else None
    markdown, rows = write_tables(outcomes, worlds, profiles, radius, out_dir)
    if out_dir is not None:
        write_queries(outcomes, out_dir)
    print(
        f"planner benchmark: {len(worlds)} worlds, profiles {', '.join(profiles)}, scenarios {', '.join(scenarios)}, "
        f"{args.repeats} repeats, this machine"
    )
    for info in infos:
        print(
            f"  {info['world']}: grid {info['grid_shape']} prepared in {info['prepare_ms']:.0f} ms (once per map "
            f"version); {info['pairs']} pairs, {info['pairs_without_line_of_sight']} without line of sight; "
            f"{len(info['targets'])} lifted targets"
        )
        regions = info["observed_per_region"]
        print(
            f"    camera path: {info['stations']} station(s); the map observed {info['observed']:.1%} of the free "
            f"space; {sum(r >= ROOM_OBSERVED for r in regions)} of {len(regions)} station regions (rooms) at least "
            f"{ROOM_OBSERVED:.0%} observed (lowest {min(regions, default=0):.1%})"
        )
    print(markdown)
    summary = _summary(outcomes, profiles, radius)
    summary["camera_paths"] = {
        info["world"]: {
            "stations": info["stations"],
            "observed": round(info["observed"], 4),
            "observed_per_region": [round(r, 4) for r in info["observed_per_region"]],
        }
        for info in infos
    }
    for line in summary.pop("lines"):
        print(line)
    if out_dir is not None:
        print(f"\nwrote {out_dir / 'results.csv'}, tables.md, queries.csv and the pictures in {out_dir}")
    if args.json:
        print(json.dumps(summary))
    return summary


def _summary(outcomes, profiles, radius_m) -> dict:
    """The headline figures: speed of each profile, the ratio, A*, and the quality targets."""
    lines = ["", "### Summary (all worlds)"]
    result: dict = {}
    for profile in profiles:
        mine = [o for o in outcomes if o.profile == profile]
        times = [t for o in mine for t in o.times_s]
        astar_ms = [o.path.stage_ms["astar"] for o in mine if o.path is not None]
        a = summarise([o for o in mine if o.query.scenario == "A"], radius_m)
        b = summarise([o for o in mine if o.query.scenario == "B" and o.query.goal_mode == "approach"], radius_m)
        c = summarise([o for o in mine if o.query.scenario == "C"], radius_m)
        ab_times = [t for o in mine if o.query.scenario in "AB" for t in o.times_s]
        flown = [o for o in mine if o.query.scenario in "AC" or o.query.goal_mode == "approach"]
        every = summarise(flown, radius_m)
        figures = {
            "time_ms_mean": float(np.mean(times)) * 1000,
            "time_ms_p50": float(np.percentile(times, 50)) * 1000,
            "time_ms_p95": float(np.percentile(times, 95)) * 1000,
            "ab_time_ms_p50": float(np.percentile(ab_times, 50)) * 1000 if ab_times else float("nan"),
            "ab_time_ms_p95": float(np.percentile(ab_times, 95)) * 1000 if ab_times else float("nan"),
            "astar_ms_p50": float(np.percentile(astar_ms, 50)) if astar_ms else float("nan"),
            "astar_ms_p95": float(np.percentile(astar_ms, 95)) if astar_ms else float("nan"),
            "astar_ms_max": float(np.max(astar_ms)) if astar_ms else float("nan"),
            "a_feasibility_pct": a["feasibility_pct"],
            "a_success_gt_pct": a["success_gt_pct"],
            "a_le_len_m": a["le_len_m"][0],
            "a_max_jerk": a["max_jerk"][0],
            "b_approach_success_gt_pct": b["success_gt_pct"],
            "c_feasibility_pct": c["feasibility_pct"],
            "c_success_gt_pct": c["success_gt_pct"],
            "fallback_pct": {"A": a["fallback_pct"], "B_approach": b["fallback_pct"], "C": c["fallback_pct"]},
            "fallback_pct_a_b_approach_c": every["fallback_pct"],
            "success_gt_pct_a_b_approach_c": every["success_gt_pct"],
            "verified_pct_a_b_approach_c": every["verified_pct"],
            "duration_to_bound_mean": every["duration_to_bound"][0],
            "fallbacks": sum(
                summarise([o for o in mine if o.world == w], radius_m)["fallbacks"] for w in {o.world for o in mine}
            ),
        }
        result[profile] = figures
        lines.append(
            f"  {profile:6s} per plan: mean {figures['time_ms_mean']:.1f} ms, p50 {figures['time_ms_p50']:.1f} ms, "
            f"p95 {figures['time_ms_p95']:.1f} ms (Scenarios A and B: p50 {figures['ab_time_ms_p50']:.1f}, p95 "
            f"{figures['ab_time_ms_p95']:.1f} ms); A* p50 {figures['astar_ms_p50']:.2f} ms, p95 "
            f"{figures['astar_ms_p95']:.2f} ms, max {figures['astar_ms_max']:.2f} ms; Scenario A feasibility "
            f"{figures['a_feasibility_pct']:.0f} %, GT success {figures['a_success_gt_pct']:.1f} %, LE-Len "
            f"{figures['a_le_len_m']:.3f} m, max jerk {figures['a_max_jerk']:.4f} m/s³; Scenario B approach GT "
            f"success {figures['b_approach_success_gt_pct']:.1f} %; Scenario C feasibility "
            f"{figures['c_feasibility_pct']:.0f} %, GT success {figures['c_success_gt_pct']:.1f} %"
        )
        lines.append(
            f"  {profile:6s} A + B approach + C ({every['queries']} queries): fallbacks to the A* seed "
            f"{figures['fallback_pct_a_b_approach_c']:.1f} % (A {a['fallback_pct']:.1f}, B approach "
            f"{b['fallback_pct']:.1f}, C {c['fallback_pct']:.1f} %), GT success "
            f"{figures['success_gt_pct_a_b_approach_c']:.1f} %, verified {figures['verified_pct_a_b_approach_c']:.1f} "
            f"%, duration / rest-to-rest bound {figures['duration_to_bound_mean']:.3f} (mean)"
        )
    if "paper" in result and "fast" in result:
        paper, fast = result["paper"], result["fast"]
        result["speedup_mean"] = paper["time_ms_mean"] / fast["time_ms_mean"]
        result["le_len_ratio_a"] = fast["a_le_len_m"] / paper["a_le_len_m"]
        lines.append(
            f"  fast vs paper, same run: {result['speedup_mean']:.1f}x faster (mean time); Scenario A LE-Len "
            f"{result['le_len_ratio_a']:.3f} x the paper's; max jerk {fast['a_max_jerk']:.4f} vs "
            f"{paper['a_max_jerk']:.4f} m/s³"
        )
    result["lines"] = lines
    return result
