"""More planners (`liftnav bench scale`): the same plan queries for a fleet's robots,
answered first by one planner process serving them all, then by planner shards (the robots dealt
among them: `liftnav up --planners N`, PLANNER_ROBOTS), in one run over the real bus: throughput
and latency side by side.

Shards, not a shared key: two planners declaring the same complete queryable get, under Zenoh's
default BEST_MATCHING target, every query at one of them (measured here: 50 of 50), and the ALL
target sends each query to both: replicas behind one key are a hot standby, not throughput.
Sharding also keeps each robot's floor-scale map and prepared grid (hundreds of MB) in one
process, so that no planner holds the whole fleet's.

The maps are a real mapped floor (the planner part of the bench maps it) served by a stand-in for
each robot's mapper: the full-map queryable a late-joining planner asks."""

import threading
import time
import uuid
from pathlib import Path

import numpy as np

from liftnav import keys
from liftnav.messages import PlanReply, PlanRequest
from liftnav_tools.stack import LocalStack
from services.mapper.occupancy import PlanningGrid
from services.mapper.slices import map_slices_message


def run_replicas(
    grid: PlanningGrid,
    pairs: list[tuple],
    *,
    robots: int,
    shards: tuple[int, ...],
    queries_per_robot: int,
    log_dir: Path,
) -> dict:
    """{shards: figures} for each planner count, the same queries each time."""
    names = [f"robot{i + 1}" for i in range(robots)]
    crop = grid.known_box()
    maps = {
        robot: map_slices_message(grid, crop, crop, robot_id=robot, map_version=1, full=True).encode()
        for robot in names
    }
    results = {}
    for count in shards:
        with LocalStack(
            services=("planner",),
            robots={r: {} for r in names},
            planner_shards=count,
            log_dir=log_dir / f"planners-{count}",
        ) as stack:
            mappers = [
                stack.session.declare_queryable(
                    keys.map_slices(robot),
                    lambda q, robot=robot: (q.reply(keys.map_slices(robot), maps[robot]), q.drop()),
                )
                for robot in names
            ]
            try:
                for robot in names:  # the planner fetches the map and prepares its grid: not timed
                    _first_answer(stack, robot, *pairs[0])
                results[count] = _load(stack, names, pairs, queries_per_robot)
                stack.check_alive()
            finally:
                for mapper in mappers:
                    mapper.undeclare()
    return results


def _first_answer(stack: LocalStack, robot: str, start, goal, *, timeout_s: float = 60.0) -> None:
    """A first query answered, asked again while none is (the planner's queryable may reach this
    session a moment after its presence)."""
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            _ask(stack, robot, start, goal, timeout_s=timeout_s)
            return
        except RuntimeError:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.2)


def _ask(stack: LocalStack, robot: str, start, goal, *, timeout_s: float = 10.0) -> tuple[PlanReply, float]:
    request = PlanRequest(robot_id=robot, request_id=uuid.uuid4().hex[:12], start_world_m=start, goal_world_m=goal)
    started = time.perf_counter()
    replies = [r.ok for r in stack.session.get(keys.plan(robot), payload=request.encode(), timeout=timeout_s) if r.ok]
    elapsed_ms = (time.perf_counter() - started) * 1000
    if len(replies) != 1:
        raise RuntimeError(f"{len(replies)} replies to a plan query for {robot}; expected one")
    return PlanReply.decode(replies[0].payload.to_bytes()), elapsed_ms


def _load(stack: LocalStack, robots: list[str], pairs: list[tuple], queries_per_robot: int) -> dict:
    """Every robot's client sends its queries one after another, all robots at once."""
    latencies: list[float] = []
    failures: list[str] = []
    lock = threading.Lock()

    def client(index: int) -> None:
        for k in range(queries_per_robot):
            start, goal = pairs[(index + k) % len(pairs)]
            reply, elapsed_ms = _ask(stack, robots[index], start, goal)
            with lock:
                latencies.append(elapsed_ms)
                if not reply.ok:
                    failures.append(reply.reason)

    threads = [threading.Thread(target=client, args=(i,)) for i in range(len(robots))]
    started = time.perf_counter()
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    wall_s = time.perf_counter() - started
    return {
        "queries": len(latencies),
        "failed": {reason: failures.count(reason) for reason in sorted(set(failures))},
        "plans_per_s": round(len(latencies) / wall_s, 2),
        "latency_ms_p50_p95": [round(float(np.percentile(latencies, q)), 1) for q in (50, 95)],
        "wall_s": round(wall_s, 1),
    }


def print_replicas(results: dict, robots: int) -> None:
    base = results.get(1)
    for count, row in results.items():
        ratio = f", {row['plans_per_s'] / base['plans_per_s']:.2f}x one planner's" if base and count != 1 else ""
        print(
            f"  planners: {count} serving {robots} robots: {row['queries']} queries, {row['plans_per_s']} plans/s"
            f"{ratio}; latency p50 / p95 {row['latency_ms_p50_p95']} ms; failed {row['failed'] or 'none'}"
        )
