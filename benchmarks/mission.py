"""`liftnav bench mission`: a simulated robot sent to objects by phrase ("go to the
couch"), flying every trajectory, in each world, with the real services over the bus.

Per world: the stack and a simulated robot (liftnav_tools/sim/robot_stack.py); after its look-around,
the world's objects (large enough to navigate to, of a class the detector knows) are split into
seen (lifted by then) and out of view (not); missions alternate between the two, each from where
the last one ended. A mission to an object out of view explores for it. Each is judged on the
world's own mesh (mission_gt.py): reachable at all, arrived or why not, ground-truth collisions of
the body and its closest approach, the time to arrival, the flown length against the shortest
path in ground truth to the same end point, the length flown while exploring, replans. A picture
per world shows the flown paths on the mesh's slice.

Faster than real time: the robot's clock runs --time-scale times the wall clock (frames at 10 Hz
of simulated time, so 10 x scale per wall second for the mapper, detector and lifter); the
services are not told, so a scale they cannot keep up with shows as late maps and replans.
"""

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import httpx
import numpy as np

from benchmarks.mission_figures import draw_missions
from benchmarks.mission_gt import ground_truth
from benchmarks.outputs import add_outputs
from liftnav_tools.argument_types import positive_float, positive_int
from liftnav_tools.sim.robot import SimRobot, SimRobotSettings
from liftnav_tools.sim.robot_stack import sim_robot_stack
from liftnav_tools.sim.world import World
from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import free_tcp_ports
from services.detector.sim_backend import COCO_NAVIGATION_LABELS

WORLDS = ("demo", "hall", "two_rooms", "office", "maze", "kitchen", "bedroom",
          "procedural:1", "procedural:2", "procedural:3")  # fmt: skip
TOKEN = "bench-mission-token-0123456789"
MIN_SIDE_M = 0.4  # objects smaller than this along every axis are not navigated to (books, cups)
MISSION_TIMEOUT_S = 400.0  # simulated seconds; a mission still going is canceled and counted failed
POLL_S = 0.2
INFLATION = 1.5  # the planner's free cells keep 1.5 r (paper III-B): so does the GT shortest path compared
TERMINAL = ("arrived", "failed", "canceled")
# a mission failed by the map: the planner found its start or goal blocked, or no way between
PLANNER_REFUSALS = ("start_blocked", "goal_blocked", "goal_unreachable", "unsafe_trajectory", "no_frontier")


@dataclass
class Mission:
    world: str
    label: str
    kind: str  # seen (lifted during the look-around) | unseen (out of view: explored for)
    reachable_gt: bool
    status: str = ""
    reason: str | None = None
    message: str = ""
    sim_s: float = 0.0  # simulated seconds from the request to the end
    flown_m: float = 0.0
    gt_shortest_m: float | None = None  # from the mission's start to where it ended, in GT, keeping 1.5 r
    gt_shortest_r_m: float | None = None  # the same keeping only r (under tables, where no planner of 1.5 r goes)
    exploration_m: float = 0.0  # flown while exploring
    replans: int = 0
    frontiers_visited: int = 0
    gt_collisions: int = 0
    gt_closest_m: float | None = None
    person_collisions: int = 0  # a world with people: the body within its radius of one, where they were then
    person_closest_m: float | None = None
    path_world_m: list = field(default_factory=list, repr=False)  # the body's positions, for the picture

    @property
    def flown_over_gt(self) -> float | None:
        if self.status != "arrived" or not self.gt_shortest_m:
            return None
        return self.flown_m / self.gt_shortest_m


def targets(world: World) -> list[str]:
    """The classes a mission may name: the detector's, of objects large enough to go to."""
    labels = set()
    for obj in world.furniture():
        lo, hi = obj.aabb()
        if obj.label in COCO_NAVIGATION_LABELS and np.max(hi - lo) >= MIN_SIDE_M:
            labels.add(obj.label)
    return sorted(labels)


def _wait_look_around(robot: SimRobot, timeout_s: float = 120.0) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if robot.clock_s > 3.0 and robot.status()["mode"] == "idle":
            return
        time.sleep(POLL_S)
    raise TimeoutError(f"the simulated robot did not finish its look-around within {timeout_s:.0f} s")


def _registry(client: httpx.Client, timeout_s: float = 30.0) -> list[dict]:
    """The robot's objects, once the lifter answers (it may still be busy with the look-around's frames)."""
    deadline = time.monotonic() + timeout_s
    while True:
        reply = client.get("/v1/robots/robot1/objects")
        if reply.status_code == 200:
            return reply.json()
        if time.monotonic() > deadline:
            raise RuntimeError(f"no registry within {timeout_s:.0f} s: {reply.status_code} {reply.text}")
        time.sleep(1.0)


def _fly(client: httpx.Client, robot: SimRobot, mission: Mission, gt, z_band) -> Mission:
    """Sends the mission's goal and follows it to its end; fills in the figures."""
    start = robot.body.position_m.copy()
    odometer, contacts, clock = robot.odometer_m, len(robot.monitor.contacts), robot.clock_s
    person_contacts = len(robot.monitor.person_contacts)
    robot.monitor.closest_m = robot.monitor.person_closest_m = np.inf  # this mission's closest approaches
    reply = client.post("/v1/robots/robot1/goals", json={"query": f"go to the {mission.label}"})
    if reply.status_code != 201:
        mission.status, mission.message = "refused", f"{reply.status_code}: {reply.text[:200]}"
        return mission
    goal = reply.json()
    explored_until = odometer if goal["status"] != "exploring" else None
    while goal["status"] not in TERMINAL:
        mission.path_world_m.append(robot.body.position_m.round(3).tolist())
        if robot.clock_s - clock > MISSION_TIMEOUT_S:
            goal = client.post(f"/v1/robots/robot1/goals/{goal['goal_id']}/cancel").json()
            goal |= {"status": "failed", "reason": "mission_timeout",
                     "message": f"still {goal['message']} after {MISSION_TIMEOUT_S:.0f} simulated s"}  # fmt: skip
            break
        time.sleep(POLL_S)
        goal = client.get(f"/v1/robots/robot1/goals/{goal['goal_id']}").json()
        if explored_until is None and goal["status"] != "exploring":
            explored_until = robot.odometer_m
    time.sleep(0.5)  # the body at rest, its last steps monitored
    mission.status, mission.reason, mission.message = goal["status"], goal.get("reason"), goal.get("message", "")
    mission.sim_s = robot.clock_s - clock
    mission.flown_m = robot.odometer_m - odometer
    mission.exploration_m = (explored_until or robot.odometer_m) - odometer if mission.kind == "unseen" else 0.0
    mission.replans, mission.frontiers_visited = goal.get("replans", 0), goal.get("frontiers_visited") or 0
    mission.gt_collisions = len(robot.monitor.contacts) - contacts
    mission.gt_closest_m = None if np.isinf(robot.monitor.closest_m) else round(float(robot.monitor.closest_m), 4)
    mission.person_collisions = len(robot.monitor.person_contacts) - person_contacts
    if robot.monitor.people:
        mission.person_closest_m = round(float(robot.monitor.person_closest_m), 4)
    if mission.status == "arrived":
        end, radius_m = robot.body.position_m, robot.settings.robot.radius_m
        mission.gt_shortest_m = gt.shortest_m(start, end, INFLATION * radius_m)
        mission.gt_shortest_r_m = gt.shortest_m(start, end, radius_m)
    return mission


def run_world(
    name: str, *, missions: int, time_scale: float, log_dir: Path, service_env: dict | None = None
) -> list[Mission]:
    """The world's missions; service_env: the services' own settings (by name), over the world's."""
    world = build_world(name)
    gt = ground_truth(world)
    settings = SimRobotSettings(time_scale=time_scale)
    lo, hi = world.bounds_m()
    z_band = (lo[2] + 0.3, hi[2] - 0.3)
    port = free_tcp_ports(1)[0]
    with sim_robot_stack(world, log_dir=log_dir / "".join(c if c.isalnum() else "-" for c in name), http_port=port,
                         token=TOKEN, settings=settings, service_env=service_env) as (stack, robot):  # fmt: skip
        with stack.client(timeout=60.0) as client:
            _wait_look_around(robot)
            time.sleep(1.0)
            seen_labels = {o["label"] for o in _registry(client)}
            wanted = targets(world)
            seen = [label for label in wanted if label in seen_labels]
            unseen = [label for label in wanted if label not in seen_labels]
            order = [x for pair in zip(seen, unseen) for x in pair] + seen[len(unseen) :] + unseen[len(seen) :]
            results = []
            for label in order[:missions]:
                kind = "seen" if label in seen_labels else "unseen"
                paths = gt.path_m_from(robot.body.position_m, INFLATION * settings.robot.radius_m)
                reachable = any(
                    gt.reachable(paths, o, z_band_world_m=z_band, clearance_m=INFLATION * settings.robot.radius_m)
                    for o in world.furniture()
                    if o.label == label
                )
                mission = _fly(client, robot, Mission(name, label, kind, reachable), gt, z_band)
                print(f"  {name}: {kind} {label}: {mission.status}"
                      f"{'' if mission.reason is None else ' (' + mission.reason + ')'} in {mission.sim_s:.1f} s, "
                      f"flown {mission.flown_m:.2f} m, GT shortest {mission.gt_shortest_m or float('nan'):.2f} m, "
                      f"GT collisions {mission.gt_collisions}{_with_people(mission)}", flush=True)  # fmt: skip
                results.append(mission)
    return results


def _with_people(mission: Mission) -> str:
    if mission.person_closest_m is None:
        return ""
    return f", person collisions {mission.person_collisions} (closest {mission.person_closest_m:.2f} m)"


def summarise(name: str, missions: list[Mission]) -> dict:
    reachable = [m for m in missions if m.reachable_gt]
    arrived = [m for m in reachable if m.status == "arrived"]
    ratios = [m.flown_over_gt for m in missions if m.kind == "seen" and m.flown_over_gt is not None]
    closest = [m.gt_closest_m for m in missions if m.gt_closest_m is not None]
    people = [m.person_closest_m for m in missions if m.person_closest_m is not None]
    return {
        "world": name,
        "missions": len(missions),
        "reachable_gt": len(reachable),
        "arrived": len(arrived),
        "arrived_pct": round(100.0 * len(arrived) / len(reachable), 1) if reachable else None,
        "gt_collisions": sum(m.gt_collisions for m in missions),
        "person_collisions": sum(m.person_collisions for m in missions),
        "person_closest_m": min(people) if people else None,
        "blocked": sum(1 for m in missions if m.reason in PLANNER_REFUSALS),
        "gt_closest_m": min(closest) if closest else None,
        "time_to_arrival_s_mean": round(float(np.mean([m.sim_s for m in arrived])), 1) if arrived else None,
        "flown_over_gt_seen_max": round(max(ratios), 3) if ratios else None,
        "flown_over_gt_seen_mean": round(float(np.mean(ratios)), 3) if ratios else None,
        "exploration_m": round(sum(m.exploration_m for m in missions), 2),
        "replans": sum(m.replans for m in missions),
        "seen_arrived_without_gt_path": sum(
            1 for m in missions if m.kind == "seen" and m.status == "arrived" and m.gt_shortest_m is None
        ),
        "failures": [f"{m.label}: {m.reason}: {m.message}" for m in missions if m.status != "arrived"],
    }


def _cells(row: dict):
    def cell(key: str, width: int) -> str:
        return f"{'-' if row[key] is None else row[key]:>{width}}"

    return cell



def add_arguments(parser) -> None:
    """`liftnav bench mission`'s arguments."""
    parser.add_argument("--worlds", type=lambda text: text.split(","), default=None,
                         help="comma-separated (default: the 7 built-in worlds and procedural:1..3)")  # fmt: skip
    parser.add_argument("--missions", type=positive_int, default=4, help="missions per world")
    parser.add_argument("--time-scale", type=positive_float, default=2.0, help="the robot's clock over the wall's")
    add_outputs(parser, "mission", "a picture per world", "the figures as JSON instead of the table")


def run(args) -> None:
    out = Path(args.out) if args.out else None
    rows, everything = [], []
    started = time.monotonic()
    for name in args.worlds or WORLDS:
        print(f"{name}: flying {args.missions} missions (robot clock {args.time_scale}x the wall clock)", flush=True)
        missions = run_world(name, missions=args.missions, time_scale=args.time_scale, log_dir=Path(args.log_dir))
        everything += missions
        rows.append(summarise(name, missions))
        if out is not None:
            picture = draw_missions(out / f"{name.replace(':', '-')}.png", build_world(name), missions)
            print(f"  picture: {picture}", flush=True)
    total = summarise("all", everything)
    wall_s = time.monotonic() - started
    sim_s = sum(m.sim_s for m in everything)
    if args.json:
        missions_out = [asdict(m) | {"flown_over_gt": m.flown_over_gt} for m in everything]
        for m in missions_out:
            m.pop("path_world_m")
        print(json.dumps({"worlds": rows, "all": total, "missions": missions_out, "wall_s": round(wall_s, 1),
                          "mission_sim_s": round(sim_s, 1), "time_scale": args.time_scale}, indent=2))  # fmt: skip
        return
    header = (f"{'world':14} {'missions':>8} {'reach':>5} {'arrived':>7} {'%':>6} {'GT coll':>7} {'closest m':>9} "
              f"{'t arr s':>7} {'flown/GT max':>12} {'mean':>6} {'explored m':>10} {'replans':>7}")  # fmt: skip
    print(header)
    for row in [*rows, total]:
        cell = _cells(row)
        print(f"{row['world']:14} {cell('missions', 8)} {cell('reachable_gt', 5)} {cell('arrived', 7)} "
              f"{cell('arrived_pct', 6)} {cell('gt_collisions', 7)} {cell('gt_closest_m', 9)} "
              f"{cell('time_to_arrival_s_mean', 7)} {cell('flown_over_gt_seen_max', 12)} "
              f"{cell('flown_over_gt_seen_mean', 6)} {cell('exploration_m', 10)} {cell('replans', 7)}")  # fmt: skip
    for row in rows:
        for failure in row["failures"]:
            print(f"  {row['world']}: {failure}")
        if row["seen_arrived_without_gt_path"]:
            print(f"  {row['world']}: {row['seen_arrived_without_gt_path']} arrivals with no GT path keeping 1.5 r "
                  "between their ends: left out of flown/GT")  # fmt: skip
    print(f"{len(everything)} missions, {sim_s:.0f} simulated s of missions in {wall_s:.0f} s wall "
          f"(robot clock {args.time_scale}x)")  # fmt: skip
