"""A fleet on one machine (`liftnav bench scale`): N robots, each streaming its own world
at R Hz into the one local stack `liftnav up --world A --world B ...` runs (a mapper and a lifter
per robot; one detector, planner and gateway for the fleet), measured from outside as an operator
would: CPU and RSS of every process from /proc, frames each mapper took in or coalesced (its
status), and goals through the gateway's REST API while the fleet streams."""

import itertools
import json
import threading
import time
from pathlib import Path

import httpx
import numpy as np

from benchmarks.process_usage import cpu_s, rss_mb
from liftnav import keys
from liftnav_tools.datasets import open_dataset
from liftnav_tools.play import play
from liftnav_tools.sim.cache import rendered_world, world_service_env
from liftnav_tools.stack import LocalStack, free_tcp_ports

FLEET_WORLDS = ("demo", "hall", "two_rooms", "office", "kitchen", "bedroom", "maze")
WARM_UP_S = 15.0  # streaming before goals are sent: each robot has looked around and lifted something


def run_fleet(*, robots: int, rate_hz: float, stream_s: float, log_dir: Path, planner_shards: int = 1) -> dict:
    worlds = {f"robot{i + 1}": world for i, world in zip(range(robots), itertools.cycle(FLEET_WORLDS))}
    datasets = {robot: open_dataset(rendered_world(world)) for robot, world in worlds.items()}
    stack = LocalStack(
        robots={robot: world_service_env(world) for robot, world in worlds.items()},
        http_port=free_tcp_ports(1)[0],
        log_dir=log_dir,
        state_dir=None,
        planner_shards=planner_shards,
    )
    stop = threading.Event()
    with stack:
        pids = {instance: process.pid for instance, process in stack.processes.items()}
        players = [
            threading.Thread(
                target=play,
                args=(stack.session, datasets[robot]),
                kwargs=dict(robot_id=robot, rate_hz=rate_hz, loops=10**6, stop=stop, show_progress=False),
                daemon=True,
            )
            for robot in worlds
        ]
        cpu_before = {instance: cpu_s(pid) for instance, pid in pids.items()}
        started = time.monotonic()
        for player in players:
            player.start()
        peak_rss = {instance: 0.0 for instance in pids}
        goal_ms: list[float] = []
        goal_statuses: list[int] = []
        with stack.client(timeout=30.0) as client:
            while (elapsed := time.monotonic() - started) < stream_s:
                for instance, pid in pids.items():
                    peak_rss[instance] = max(peak_rss[instance], rss_mb(pid))
                if elapsed > WARM_UP_S:
                    for robot in worlds:
                        _send_goal(client, robot, goal_ms, goal_statuses)
                time.sleep(1.0)
            elapsed = time.monotonic() - started
            cpu = {instance: (cpu_s(pid) - cpu_before[instance]) / elapsed for instance, pid in pids.items()}
            mappers = _mapper_statuses(stack)
        stop.set()
        for player in players:
            player.join(timeout=10)
        stack.check_alive()
    per_robot = {
        robot: {
            "world": world,
            "cpu_cores": round(sum(c for i, c in cpu.items() if stack.robot_of(i) == robot), 3),
            "rss_mb": round(sum(m for i, m in peak_rss.items() if stack.robot_of(i) == robot), 1),
            "frames_integrated": mappers.get(robot, {}).get("frames_integrated"),
            "frames_coalesced": mappers.get(robot, {}).get("frames_coalesced"),
        }
        for robot, world in worlds.items()
    }
    return {
        "robots": robots,
        "rate_hz": rate_hz,
        "stream_s": round(elapsed, 1),
        "planner_shards": planner_shards,
        "per_robot": per_robot,
        "per_process": {i: {"cpu_cores": round(cpu[i], 3), "rss_mb": round(peak_rss[i], 1)} for i in sorted(pids)},
        "per_robot_instances": sorted(i for i in pids if stack.robot_of(i) is not None),
        "cpu_cores_total": round(sum(cpu.values()), 2),
        "rss_mb_total": round(sum(peak_rss.values()), 1),
        "goals": len(goal_ms),
        "goal_statuses": {str(s): goal_statuses.count(s) for s in sorted(set(goal_statuses))},
        "goal_ms_p50_p95_max": [round(float(np.percentile(goal_ms, q)), 1) for q in (50, 95, 100)] if goal_ms else None,
    }


def _send_goal(client: httpx.Client, robot: str, goal_ms: list[float], statuses: list[int]) -> None:
    """A goal to the robot's first lifted object, timed, when it has one."""
    objects = client.get(f"/v1/robots/{robot}/objects")
    if objects.status_code != 200 or not objects.json():
        return
    target = objects.json()[0]
    started = time.perf_counter()
    response = client.post(f"/v1/robots/{robot}/goals", json={"object_id": target["id"]})
    goal_ms.append((time.perf_counter() - started) * 1000)
    statuses.append(response.status_code)


def _mapper_statuses(stack: LocalStack) -> dict[str, dict]:
    replies = [r.ok for r in stack.session.get(keys.status("mapper", "*"), timeout=5.0) if r.ok is not None]
    statuses = [json.loads(r.payload.to_bytes()) for r in replies]
    return {s["robot_id"]: s for s in statuses}


def print_fleet(result: dict) -> None:
    print(
        f"  fleet: {result['robots']} robots at {result['rate_hz']} Hz each for {result['stream_s']} s under one "
        f"local stack ({result['planner_shards']} planner), this machine: {result['cpu_cores_total']} cores, "
        f"{result['rss_mb_total']} MB in all"
    )
    for robot, row in result["per_robot"].items():
        print(
            f"    {robot} ({row['world']}): mapper + lifter {row['cpu_cores']} cores, {row['rss_mb']} MB; "
            f"{row['frames_integrated']} frames integrated, {row['frames_coalesced']} coalesced"
        )
    shared = {i: r for i, r in result["per_process"].items() if i not in result["per_robot_instances"]}
    print("    shared: " + ", ".join(f"{i} {r['cpu_cores']} cores {r['rss_mb']} MB" for i, r in shared.items()))
    print(
        f"    goals through the gateway while streaming: {result['goals']} (statuses {result['goal_statuses']}), "
        f"latency p50 / p95 / max {result['goal_ms_p50_p95_max']} ms"
    )
