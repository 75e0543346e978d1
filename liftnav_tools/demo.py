"""`make demo`: the stack on the `demo` world, "go to the tv" through REST, a summary, a picture
and a recording of the session (out/demo.mcap: open it in Foxglove, record.py)."""

import json
import threading
import time
from pathlib import Path

import numpy as np

from liftnav import keys
from liftnav.geometry import point_to_aabb_distance
from liftnav.map_grid import apply_slices
from liftnav.messages import MapSlices, ObjectList
from liftnav.polyline import path_length_m
from liftnav.robot_description import RobotFleet
from liftnav_tools.datasets import open_dataset
from liftnav_tools.evaluation import SurfaceDistance, min_clearance_m, rest_to_rest_bound_s
from liftnav_tools.gateway_client import wait_until_lifted
from liftnav_tools.picture import draw_top_down
from liftnav_tools.play import play
from liftnav_tools.record import Recorder
from liftnav_tools.sim.cache import rendered_world, world_service_env
from liftnav_tools.stack import LocalStack, free_tcp_ports

ROBOT = "robot1"


def fetch(stack: LocalStack, key: str, message_type):
    """One service's answer to a bus query (the full map, the registry)."""
    for reply in stack.session.get(key, timeout=5.0):
        if reply.ok is not None:
            return message_type.decode(reply.ok.payload.to_bytes())
    raise RuntimeError(f"nothing answered the query on {key}")


def run_demo(out_dir: Path, *, port: int | None = None, rate_hz: float = 10.0) -> dict:
    started = time.monotonic()
    out_dir = Path(out_dir)
    dataset_dir = rendered_world("demo")
    port = port or free_tcp_ports(1)[0]
    with LocalStack(
        robot_id=ROBOT, http_port=port, log_dir=out_dir / "logs", service_env=world_service_env("demo")
    ) as stack:
        print(f"stack up in {time.monotonic() - started:.1f} s; gateway on http://127.0.0.1:{port}", flush=True)
        out_dir.mkdir(parents=True, exist_ok=True)
        recorder = Recorder(stack.session, ROBOT, out_dir / "demo.mcap")
        player = threading.Thread(
            target=play, args=(stack.session, open_dataset(dataset_dir)), kwargs={"robot_id": ROBOT, "rate_hz": rate_hz}
        )
        player.start()
        player.join()
        stack.check_alive()
        with stack.client(timeout=30.0) as client:
            wait_until_lifted(client, "tv", timeout_s=60.0, robot_id=ROBOT)
            response = client.post(f"/v1/robots/{ROBOT}/goals", json={"query": "go to the tv"})
            if response.status_code != 201:
                raise RuntimeError(f"goal request failed: {response.status_code} {response.text}")
            goal = response.json()
        robot_map = apply_slices(None, fetch(stack, keys.map_slices(ROBOT), MapSlices))
        registry = fetch(stack, keys.objects(ROBOT), ObjectList).objects
        time.sleep(0.5)  # the trajectory's publication reaches the recorder
        recorded = recorder.close()
    if goal["status"] != "handed_over":
        raise RuntimeError(f"the goal failed: {goal['reason']}: {goal['message']}")
    points = np.array(goal["trajectory"]["points"])
    ground_truth = SurfaceDistance.from_ply(dataset_dir / "mesh.ply")
    straight_m = float(np.linalg.norm(points[-1] - points[0]))
    length_m = path_length_m(points)
    duration_s = goal["trajectory"]["times_s"][-1]
    robot = RobotFleet().description_for(ROBOT)  # as the demo's planner reads it
    bound_s = rest_to_rest_bound_s(length_m, v_max_mps=robot.v_max_mps, a_max_mps2=robot.a_max_mps2)
    tv = next(o for o in json.loads((dataset_dir / "objects.json").read_text()) if o["label"] == "tv")
    summary = {
        "target_label": goal["target"]["label"],
        "target_position_m": np.round(goal["target"]["position"], 3).tolist(),
        "goal_position_m": np.round(goal["goal_position"], 3).tolist(),
        "planner": goal["planner"],
        "planning_time_ms": round(goal["planning_time_ms"], 1),
        "path_length_m": round(length_m, 3),
        "straight_distance_m": round(straight_m, 3),
        "path_to_straight": round(length_m / straight_m, 3),
        "straight_line_clear_gt": bool(min_clearance_m(np.array([points[0], points[-1]]), ground_truth) >= 0.1),
        "duration_s": round(duration_s, 2),
        "duration_bound_s": round(bound_s, 2),  # rest to rest along the path's length at v_max, a_max
        "duration_to_bound": round(duration_s / bound_s, 3),
        "min_clearance_map_m": round(goal["min_clearance_m"], 3),
        "verified": goal["verified"],
        "min_clearance_gt_m": round(min_clearance_m(points, ground_truth), 3),
        "end_to_tv_surface_m": round(
            float(point_to_aabb_distance(points[-1:], np.array(tv["aabb_min"]), np.array(tv["aabb_max"]))[0]), 3
        ),
        "objects_lifted": len(registry),
    }
    picture = draw_top_down(
        out_dir / "demo.png",
        robot_map,
        height_m=float(np.median(points[:, 2])),
        objects=registry,
        trajectory_world_m=points,
        title=(
            f'"go to the tv": {summary["planner"]}, {summary["path_length_m"]} m '
            f"({summary['path_to_straight']}x straight) in {summary['duration_s']} s "
            f"({summary['duration_to_bound']}x bound)"
        ),
    )
    summary["picture"] = str(picture)
    summary["recording"] = f"{out_dir / 'demo.mcap'} ({recorded['frames']} frames, {recorded['maps']} maps, " + (
        f"{recorded['object_updates']} object updates, {recorded['trajectories']} trajectories; open it in Foxglove)"
    )
    summary["demo_wall_time_s"] = round(time.monotonic() - started, 1)
    (out_dir / "demo.json").write_text(json.dumps(summary, indent=2))
    return summary
