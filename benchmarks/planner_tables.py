"""The planner benchmark's tables: the paper's columns (Tables I and II) as mean ± std in
markdown, with the trajectory's duration against the straight rest-to-rest bound for its length
and the share of plans that fell back to the A* seed; DIR/results.csv with one row per world x
profile x scenario x goal mode (and an `all` row over the worlds)."""

import csv
from pathlib import Path

import numpy as np

from benchmarks.planner_queries import Outcome
from liftnav_tools.evaluation import rest_to_rest_bound_s
from services.planner.planning import PlannerParams

LIMITS = {"v_max_mps": PlannerParams.v_max_mps, "a_max_mps2": PlannerParams.a_max_mps2}

COLUMNS = [
    "world",
    "profile",
    "scenario",
    "goal_mode",
    "queries",
    "feasibility_pct",
    "success_gt_pct",
    "time_s_mean",
    "time_s_p50",
    "time_s_p95",
    "margin_m",
    "path_len_m",
    "le_len_m",
    "avg_jerk",
    "max_jerk",
    "duration_s",
    "duration_bound_s",
    "duration_to_bound",
    "fallback_pct",
    "verified_pct",
]


def _mean_std(values) -> tuple[float, float]:
    values = np.asarray([v for v in values if np.isfinite(v)], float)
    return (float(values.mean()), float(values.std())) if len(values) else (float("nan"), float("nan"))


def _bound_s(outcome: Outcome) -> float:
    """The least rest-to-rest time for the trajectory's length (LE-Len) in a straight line."""
    return rest_to_rest_bound_s(outcome.path.le_length_m, **LIMITS)


def summarise(outcomes: list[Outcome], radius_m: float) -> dict:
    feasible = [o for o in outcomes if o.path is not None]
    times = [t for o in outcomes for t in o.times_s]
    n = max(len(outcomes), 1)
    return {
        "queries": len(outcomes),
        "feasibility_pct": 100.0 * len(feasible) / n,
        "success_gt_pct": 100.0 * sum(o.clearance_m >= radius_m for o in feasible) / n,
        "time_s": _mean_std(times),
        "time_s_p50": float(np.percentile(times, 50)) if times else float("nan"),
        "time_s_p95": float(np.percentile(times, 95)) if times else float("nan"),
        "margin_m": _mean_std([o.clearance_m - radius_m for o in feasible]),
        "path_len_m": _mean_std([o.path.path_length_m for o in feasible]),
        "le_len_m": _mean_std([o.path.le_length_m for o in feasible]),
        "avg_jerk": _mean_std([o.avg_jerk for o in feasible]),
        "max_jerk": _mean_std([o.max_jerk for o in feasible]),
        "duration_s": _mean_std([o.path.duration_s for o in feasible]),
        "duration_bound_s": _mean_std([_bound_s(o) for o in feasible]),
        "duration_to_bound": _mean_std([o.path.duration_s / _bound_s(o) for o in feasible]),
        "fallbacks": sum(o.path.planner != o.profile for o in feasible),
        "fallback_pct": 100.0 * sum(o.path.planner != o.profile for o in feasible) / n,
        "verified_pct": 100.0 * sum(o.path.verified for o in feasible) / n,
        "reasons": sorted({o.reason for o in outcomes if o.path is None}),
        "astar_ms": [o.path.stage_ms.get("astar", np.nan) for o in feasible],
    }


def _groups(outcomes: list[Outcome], worlds: list[str], profiles: list[str]):
    """(world, profile, scenario, goal_mode, outcomes) for every combination present, and 'all' worlds."""
    keys = sorted({(o.query.scenario, o.query.goal_mode) for o in outcomes}, key=lambda k: (k[0], k[1] != "approach"))
    for scenario, mode in keys:
        for world in [*worlds, "all"]:
            for profile in profiles:
                chosen = [
                    o
                    for o in outcomes
                    if o.profile == profile
                    and o.query.scenario == scenario
                    and o.query.goal_mode == mode
                    and (world == "all" or o.world == world)
                ]
                if chosen:
                    yield world, profile, scenario, mode, chosen


def _fmt(pair, digits=2) -> str:
    mean, std = pair
    return "—" if not np.isfinite(mean) else f"{mean:.{digits}f} ± {std:.{digits}f}"


def write_tables(outcomes, worlds, profiles, radius_m, out_dir: Path | None) -> str:
    lines, rows = [], []
    current = None
    for world, profile, scenario, mode, chosen in _groups(outcomes, worlds, profiles):
        s = summarise(chosen, radius_m)
        if (scenario, mode) != current:
            current = (scenario, mode)
            title = {
                "A": "Table I — Scenario A (start/goal pairs)",
                "B": f"Table II — Scenario B ({mode})",
                "C": f"Table III — Scenario C, from where the robot stands ({mode})",
            }[scenario]
            lines += [
                "",
                f"### {title}",
                "",
                "| World | Profile | Feasibility % | Success (GT) % | Time (s) | Margin (m) | Path Len (m) "
                "| LE-Len (m) | Avg Jerk (m/s³) | Max Jerk (m/s³) | Duration (s) | Duration / bound | Fallback % |",
                "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
            ]
        name = f"**{world}**" if world == "all" else world
        lines.append(
            f"| {name} | {profile} | {s['feasibility_pct']:.0f} | {s['success_gt_pct']:.0f} | {_fmt(s['time_s'], 3)} "
            f"| {_fmt(s['margin_m'])} | {_fmt(s['path_len_m'])} | {_fmt(s['le_len_m'])} | {_fmt(s['avg_jerk'], 4)} "
            f"| {_fmt(s['max_jerk'], 4)} | {_fmt(s['duration_s'])} | {_fmt(s['duration_to_bound'])} "
            f"| {s['fallback_pct']:.0f} |"
        )
        rows.append(
            {
                "world": world,
                "profile": profile,
                "scenario": scenario,
                "goal_mode": mode,
                "queries": s["queries"],
                "feasibility_pct": round(s["feasibility_pct"], 2),
                "success_gt_pct": round(s["success_gt_pct"], 2),
                "time_s_mean": round(s["time_s"][0], 5),
                "time_s_p50": round(s["time_s_p50"], 5),
                "time_s_p95": round(s["time_s_p95"], 5),
                "margin_m": round(s["margin_m"][0], 4),
                "path_len_m": round(s["path_len_m"][0], 4),
                "le_len_m": round(s["le_len_m"][0], 4),
                "avg_jerk": round(s["avg_jerk"][0], 6),
                "max_jerk": round(s["max_jerk"][0], 6),
                "duration_s": round(s["duration_s"][0], 4),
                "duration_bound_s": round(s["duration_bound_s"][0], 4),
                "duration_to_bound": round(s["duration_to_bound"][0], 4),
                "fallback_pct": round(s["fallback_pct"], 2),
                "verified_pct": round(s["verified_pct"], 2),
            }
        )
    markdown = "\n".join(lines)
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        with open(out_dir / "results.csv", "w", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=COLUMNS)
            writer.writeheader()
            writer.writerows(rows)
        (out_dir / "tables.md").write_text(markdown + "\n")
    return markdown, rows


def write_queries(outcomes: list[Outcome], out_dir: Path) -> Path:
    """DIR/queries.csv: one row per query and profile (times: the median over the repeats)."""
    path = out_dir / "queries.csv"
    out_dir.mkdir(parents=True, exist_ok=True)
    fields = [
        "world", "profile", "scenario", "goal_mode", "query", "target", "line_of_sight", "time_s", "planner",
        "fallback_reason", "reason", "clearance_m", "map_clearance_m", "verified", "path_len_m", "le_len_m",
        "duration_s", "duration_bound_s", "max_jerk", "stage_ms",
    ]  # fmt: skip
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        writer.writeheader()
        for o in outcomes:
            writer.writerow(
                {
                    "world": o.world,
                    "profile": o.profile,
                    "scenario": o.query.scenario,
                    "goal_mode": o.query.goal_mode,
                    "query": o.query_index,
                    "target": o.query.target,
                    "line_of_sight": o.query.line_of_sight,
                    "time_s": round(float(np.median(o.times_s)), 5),
                    "planner": o.path.planner if o.path else "",
                    "fallback_reason": (o.path.fallback_reason or "") if o.path else "",
                    "reason": o.reason,
                    "clearance_m": round(o.clearance_m, 4),
                    "map_clearance_m": round(o.path.min_clearance_m, 4) if o.path else "",
                    "verified": o.path.verified if o.path else "",
                    "duration_s": round(o.path.duration_s, 3) if o.path else "",
                    "duration_bound_s": round(_bound_s(o), 3) if o.path else "",
                    "path_len_m": round(o.path.path_length_m, 4) if o.path else "",
                    "le_len_m": round(o.path.le_length_m, 4) if o.path else "",
                    "max_jerk": round(o.max_jerk, 6),
                    "stage_ms": " ".join(f"{k}={v:.1f}" for k, v in o.path.stage_ms.items()) if o.path else "",
                }
            )
    return path
