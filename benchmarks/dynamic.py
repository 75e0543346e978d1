"""`liftnav bench dynamic`: people walk through rendered worlds (`NAME+people=N`, people.py); the
map is scored against the room as it is, with the mapper keeping people out and without.

For each world and each mode (people masked out, the default; and off: MAPPER_PEOPLE_LABELS=[]),
a mapper and the detector (the `sim` backend on the renderer's instance images, with its noise: a
tenth of the people missed per frame, boxes and masks jittered) run as services on a real bus;
the world's frames are played in step with the mapper, 0.1 s apart in the people's time. After
every frame the mapper's planning map (its full-map queryable, as a planner that joins late asks
for it) is scored:

- **ghosts**: occupied cells GHOST_MIN_M or more from every surface of the room (the world's static
  mesh: a person is no surface to keep) and within SWEPT_MARGIN_M of where a person has walked;
- **holes**: free cells a surface of the room passes through (within half a cell of the centre).

In a `+changes` world (scripted_changes.py) a lifter runs too, and the registry's reports of the
changes are scored (dynamic_changes.py); the ghosts are taken against the room's surfaces before
and after its changes, the holes against the room at the end.

Then, per mode, a simulated robot flies --missions missions by phrase in the world with its people
(benchmarks/mission.py, the world's scripted changes left out): its collisions with the room and
with each person where they were at that moment, and the missions the planner refused (blocked).

Ghosts are also taken at 0, 1, 2 and 5 s after each time a person left the camera's view (the last
frame with their pixels), counting the cells near that person's walk; and how far the people the
mapper tells the planner of (keys.people: obstacles while seen) stand from where each person in
view is. A picture per world: the slice at GHOST_SLICE_Z_M with the ghosts in red, both modes
side by side.
"""

import json
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from benchmarks.dynamic_changes import score_changes
from benchmarks.outputs import add_outputs
from benchmarks.slice_panels import slice_panel, write_row
from liftnav import keys
from liftnav.bus import BusCounters, declare_publisher, subscribe
from liftnav.images import decode_uint16_png
from liftnav.map_follower import MapFollower
from liftnav.messages import MapSlices, ObjectChange, PeopleSeen
from liftnav_tools.datasets import open_dataset
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.play import MapperProgress, frame_message
from liftnav_tools.sim.cache import rendered_world, world_service_env
from liftnav_tools.sim.export import FRAME_RATE_HZ
from liftnav_tools.sim.scripted_changes import world_at
from liftnav_tools.sim.worlds import build_world
from liftnav_tools.stack import LocalStack, free_tcp_ports

ROBOT = "bench"
WORLDS = ("demo+people=2+changes", "procedural:3+people=2+changes", "procedural:7+people=3+changes")
MODES = {"masked": {}, "unmasked": {"MAPPER_PEOPLE_LABELS": "[]"}}
GHOST_MIN_M = 0.1  # two planning cells: TSDF noise at a surface is nearer
SWEPT_MARGIN_M = 0.15  # beyond a person's radius
AFTER_LEAVING_S = (0.0, 1.0, 2.0, 5.0)
VISIBLE_PX = 50  # a person with fewer pixels in a frame is not in view
GHOST_SLICE_Z_M = 1.0


def add_arguments(parser) -> None:
    parser.add_argument("--worlds", default=",".join(WORLDS), help="comma-separated worlds with people")
    parser.add_argument("--frames", type=int, default=None, help="frames per world (default: the world's own)")
    parser.add_argument("--missions", type=int, default=2,
                        help="missions a simulated robot flies per world and mode (0: none)")  # fmt: skip
    add_outputs(parser, "dynamic", "a picture per world", "also print the figures as one JSON object, last line")


class RoomNow:
    """The ground truth of a rendered world with people: its static surfaces, and where each
    person walked and was in view, frame by frame."""

    def __init__(self, dataset_dir: Path, world) -> None:
        final = world_at(world, 1, 1)  # the room after its scripted changes (the world itself, without)
        vertices, triangles, _ = final.mesh_arrays()
        self.final_surface = SurfaceDistance(vertices, triangles)  # holes: in the map at the end
        self.surface = self.final_surface  # ghosts: against a surface the room had at any time
        if world.changes:
            first_vertices, first_triangles, _ = world.mesh_arrays()
            vertices = np.vstack([first_vertices, vertices])
            triangles = np.vstack([first_triangles, triangles + len(first_vertices)])
            self.surface = SurfaceDistance(vertices, triangles)
        people = dataset_dir / "people.json"
        track = json.loads(people.read_text()) if people.is_file() else {"people": [], "frames": []}
        self.people = track["people"]
        self.positions = np.asarray(track["frames"], float).reshape(-1, len(self.people), 2)  # (frames, people, 2)
        self.floor_z_m = float(world.bounds_m()[0][2])
        changes = dataset_dir / "changes.json"
        self.changes = json.loads(changes.read_text()) if changes.is_file() else []

    def visible(self, frames) -> np.ndarray:
        """(frames, people) bool: the person shows VISIBLE_PX pixels or more in the frame."""
        ids = np.asarray([p["id"] for p in self.people])
        instances = (decode_uint16_png(f.instance_png) for f in frames)  # each image decoded once
        return np.asarray([(instance[..., None] == ids).sum(axis=(0, 1)) >= VISIBLE_PX for instance in instances])

    def near_walk(self, points: np.ndarray, through_frame: int, person: int | None = None) -> np.ndarray:
        """Which points lie within a person's radius + SWEPT_MARGIN_M of where they (or anyone,
        person None) stood up to through_frame, below their height."""
        near = np.zeros(len(points), bool)
        for k, p in enumerate(self.people):
            if person is not None and k != person:
                continue
            walked = self.positions[: through_frame + 1, k]
            d = np.linalg.norm(points[:, None, :2] - walked[None], axis=2).min(axis=1)
            below = points[:, 2] <= self.floor_z_m + p["height_m"] + SWEPT_MARGIN_M
            near |= (d <= p["radius_m"] + SWEPT_MARGIN_M) & below
        return near

    def score(self, robot_map, through_frame: int) -> dict:
        """Ghost cells: their centres, and for each person the ones near their walk."""
        occupied = _centres(robot_map, MapSlices.OCCUPIED)
        far = occupied[self.surface(occupied) >= GHOST_MIN_M] if len(occupied) else occupied
        ghosts = far[self.near_walk(far, through_frame)]
        by_person = [int(np.count_nonzero(self.near_walk(ghosts, through_frame, k))) for k in range(len(self.people))]
        return {"ghosts": ghosts, "ghosts_by_person": by_person}

    def holes(self, robot_map) -> int:
        """Free cells a surface of the room passes through (within half a cell of the centre)."""
        free = _centres(robot_map, MapSlices.FREE)
        return int(np.count_nonzero(self.final_surface(free) <= robot_map.cell_size_m / 2)) if len(free) else 0


def _centres(robot_map, state: int) -> np.ndarray:
    """The world centres of the map's cells in that state."""
    return robot_map.origin_world_m + (np.argwhere(robot_map.states == state) + 0.5) * robot_map.cell_size_m


def run_world(name: str, mode: str, args, log_dir: Path) -> dict:
    world = build_world(name)
    if not world.people and not world.changes:
        raise ValueError(f"{name} has no people and no changes: name one with them, e.g. {name}+people=2+changes")
    dataset_dir = rendered_world(world, n_frames=args.frames)
    frames = open_dataset(dataset_dir)
    room = RoomNow(dataset_dir, world)
    env = world_service_env(world)
    env["mapper"] = env["mapper"] | MODES[mode] | {"MAPPER_PUBLISH_RATE_HZ": "0.5"}
    port = free_tcp_ports(1)[0]
    scores, period_ns = [], int(1e9 / FRAME_RATE_HZ)
    with LocalStack(robot_id=ROBOT, http_port=port, log_dir=log_dir / f"{_slug(name)}-{mode}",
                    services=("mapper", "detector", "lifter"), service_env=env) as stack:  # fmt: skip
        progress = MapperProgress(stack.session, ROBOT)
        changes: list[ObjectChange] = []  # what the registry reports of the room changing
        reports = subscribe(stack.session, keys.object_changes(ROBOT), ObjectChange, lambda _k, m: changes.append(m),
                            BusCounters())  # fmt: skip
        obstacles: list[PeopleSeen] = []  # what the planner is told of the people (keys.people)
        listener = subscribe(stack.session, keys.people(ROBOT), PeopleSeen, lambda _k, m: obstacles.append(m),
                             BusCounters())  # fmt: skip
        maps = MapFollower(stack.session, BusCounters(), query_timeout_s=10)
        publisher = declare_publisher(stack.session, keys.rgbd(ROBOT))  # none dropped on the way
        try:
            started = time.perf_counter()
            for i, frame in enumerate(tqdm(frames, desc=f"{name} {mode}", unit="frame", leave=False)):
                publisher.put(frame_message(frame, ROBOT, i * period_ns).encode())
                if not progress.wait_for(frame.frame_id, timeout_s=30):
                    raise RuntimeError(f"the mapper never fused frame {i} of {name}; see {log_dir}")
                maps.fetch_full(ROBOT)
                scores.append(room.score(maps.get(ROBOT), i))
            wall_s = time.perf_counter() - started
            mapper = stack.service_status("mapper", ROBOT)
            lifter = _lifter_caught_up(stack, len(frames))
        finally:
            publisher.undeclare()
            listener.undeclare()
            reports.undeclare()
            progress.close()
        final_map = maps.get(ROBOT)
    visible = room.visible(frames)
    errors_m = [
        min(np.hypot(*np.subtract(p.centre_world_m, room.positions[i, k])) for p in seen.people)
        for seen in obstacles
        if seen.people and (i := int(round(seen.stamp_ns / period_ns))) < len(frames)
        for k in np.flatnonzero(visible[i])
    ]
    after = {f"{s:.0f}s": 0 for s in AFTER_LEAVING_S}
    for k in range(len(room.people)):
        for left in np.flatnonzero(visible[:-1, k] & ~visible[1:, k]) + 1:
            for s in AFTER_LEAVING_S:
                at = int(left + round(s * FRAME_RATE_HZ))
                if at < len(scores):
                    after[f"{s:.0f}s"] = max(after[f"{s:.0f}s"], scores[at]["ghosts_by_person"][k])
    return {
        "world": name,
        "mode": mode,
        "frames": len(frames),
        "frames_with_people_in_view": int(visible.any(axis=1).sum()),
        "ghost_cells_final": len(scores[-1]["ghosts"]),
        "ghost_cells_max": max(len(s["ghosts"]) for s in scores),
        "ghost_cells_after_leaving_view": after,
        "holes_final": room.holes(final_map),  # of the map at the end only: the figure reported
        "obstacle_lists_with_people": sum(1 for seen in obstacles if seen.people),
        "obstacle_centre_error_m_median": round(float(np.median(errors_m)), 3) if errors_m else None,
        "mapper_people": mapper["people"],
        "voxels_cleared": mapper["voxels_cleared"],
        "registry": score_changes(room.changes, changes, frames, period_ns) if room.changes else None,
        "lifter_frames_lifted": lifter,
        "wall_s": round(wall_s, 1),
        "_map": final_map,
        "_ghosts": scores[-1]["ghosts"],
        "_room": room,
        "_scores": scores,
    }


def _lifter_caught_up(stack, n_frames: int, timeout_s: float = 60.0) -> int:
    """Waits until the lifter has weighed every frame's detections (its joined frames); how many it did."""
    deadline = time.monotonic() + timeout_s
    while True:
        status = stack.service_status("lifter", ROBOT)
        joined = int(status["frames_joined"])
        if joined >= n_frames or time.monotonic() > deadline:
            return joined
        time.sleep(0.2)


def picture(results: list[dict], out_path: Path) -> None:
    """The slice at GHOST_SLICE_Z_M of each mode's final map, ghosts red, people's walks blue."""
    panels = []
    for r in results:
        m = r["_map"]
        k = int(np.clip((GHOST_SLICE_Z_M - m.origin_world_m[2]) / m.cell_size_m, 0, m.states.shape[2] - 1))
        states = m.states[:, :, k]
        image = np.full((*states.shape, 3), 150, np.uint8)
        image[states == MapSlices.FREE] = 255
        image[states == MapSlices.OCCUPIED] = 30
        ghosts = r["_ghosts"]
        cells = np.floor((ghosts - m.origin_world_m) / m.cell_size_m).astype(int)
        for i, j, _ in cells[np.abs(cells[:, 2] - k) <= 1] if len(cells) else []:
            image[i, j] = (0, 0, 230)  # BGR red
        for walk in r["_room"].positions.transpose(1, 0, 2):
            ij = np.floor((walk - m.origin_world_m[:2]) / m.cell_size_m).astype(int)
            for i, j in ij:
                if 0 <= i < image.shape[0] and 0 <= j < image.shape[1] and states[i, j] != MapSlices.OCCUPIED:
                    image[i, j] = (220, 120, 40)
        panels.append(slice_panel(image, f"{r['mode']}: {r['ghost_cells_final']} ghost cells", 4))
    write_row(panels, out_path)


def _slug(name: str) -> str:
    return "".join(c if c.isalnum() else "-" for c in name)


def fly_missions(name: str, mode: str, missions: int, log_dir: Path) -> dict:
    """The mission bench's missions (benchmarks/mission.py) in the world with its people, without
    its scripted changes: arrivals, collisions with the room and with the people where they were,
    missions the planner refused (blocked)."""
    from benchmarks.mission import run_world as run_missions
    from benchmarks.mission import summarise
    from liftnav_tools.sim.scripted_changes import CHANGES_SUFFIX

    world = name.replace(CHANGES_SUFFIX, "")
    flown = run_missions(world, missions=missions, time_scale=2.0, log_dir=log_dir / f"missions-{mode}",
                         service_env={"mapper": MODES[mode]})  # fmt: skip
    summary = summarise(world, flown)
    keys = ("missions", "reachable_gt", "arrived", "gt_collisions", "gt_closest_m", "person_collisions",
            "person_closest_m", "blocked", "failures")  # fmt: skip
    return {k: summary[k] for k in keys}


def run(args) -> None:
    figures = []
    for name in [w.strip() for w in args.worlds.split(",") if w.strip()]:
        results = [run_world(name, mode, args, Path(args.log_dir)) for mode in MODES]
        for r in results:
            if args.missions > 0 and build_world(name).people:
                r["missions"] = fly_missions(name, r["mode"], args.missions, Path(args.log_dir))
            shown = {k: v for k, v in r.items() if not k.startswith("_")}
            figures.append(shown)
            print(f"{name:22s} {r['mode']:9s} ghosts {r['ghost_cells_final']:5d} (max {r['ghost_cells_max']:5d}), "
                  f"after leaving view {r['ghost_cells_after_leaving_view']}, holes {r['holes_final']}, "
                  f"{r['frames_with_people_in_view']}/{r['frames']} frames show people, "
                  f"masked {r['mapper_people']['frames_masked']} frames, cleared {r['voxels_cleared']} voxels seen "
                  f"through, people told the planner in {r['obstacle_lists_with_people']} lists "
                  f"({r['obstacle_centre_error_m_median']} m off, median), {r['wall_s']} s", flush=True)  # fmt: skip
            for change in (r["registry"] or {}).get("changes", []):
                print(f"  {change['label']} {change['kind']} at frame {change['changed_at_frame']}, first shown at "
                      f"{change['first_shown_frame']}: reported {change['reported']} at {change['reported_at_frame']} "
                      f"({change['latency_s']} s, within limit: {change['within_limit']})")  # fmt: skip
            if "missions" in r:
                m = r["missions"]
                print(f"  missions: {m['arrived']}/{m['reachable_gt']} reachable arrived of {m['missions']}, "
                      f"person collisions {m['person_collisions']} (closest {m['person_closest_m']} m), "
                      f"GT collisions {m['gt_collisions']}, blocked {m['blocked']}; {m['failures']}")  # fmt: skip
            for wrong in (r["registry"] or {}).get("wrong_reports", []):
                print(f"  WRONG: {wrong['label']} #{wrong['object_id']} {wrong['kind']} at frame {wrong['at_frame']}: "
                      f"{wrong['evidence']}")  # fmt: skip
        if args.out:
            path = Path(args.out) / f"{_slug(name)}.png"
            picture(results, path)
            print(f"  picture: {path}")
    if args.json:
        print(json.dumps({"worlds": figures}))
