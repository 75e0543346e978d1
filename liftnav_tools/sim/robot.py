"""A simulated robot on the bus (`liftnav sim robot --world W`): a body of the planner's
radius in a world, flying the newest trajectory published for its robot, with a camera on it that
renders colour, depth and instance ids (the `sim` detector's input) and publishes them with its
pose at 10 Hz, so what it sees while it flies updates the map and the registry. It starts with a
look-around (a turn in place, a rise of 0.3 m and another turn: the lifter confirms only what two
camera positions saw) and a ground-truth monitor records every moment it comes closer than its radius
to the world's mesh. A trajectory planned while it moved starts at the pose it was planned from:
the body joins it at the time that passed since (at most MAX_JOIN_S). A trajectory to an
exploration's frontier ends in a look-around, and it reports `arrived` once that is done. Its world
can change while it runs (world_edits.py: a script, or the `sim/edit` queryable).

With drift (sim/pose_drift.py) it reports what a drifting odometry would: its frames, pose and
progress carry the drifted pose, a trajectory it is sent (planned in that drifted frame) is flown
where the error at its receipt puts it in the world, and each loop it closes goes out as pose
corrections on `<robot>/pose/corrections`; the ground-truth monitor watches the true body.

Its clock is the wall clock, or time_scale times faster: the body is stepped by the (scaled) time
that passed, in steps of at most PHYSICS_STEP_S, and a frame is rendered and published every
1/rate_hz of simulated time; the trajectories it is sent are timed in simulated seconds."""

import json
import logging
import threading
import time
from dataclasses import dataclass

import cv2
import numpy as np

from liftnav import keys
from liftnav.bus import BusCounters, declare_presence, declare_publisher, declare_status, subscribe
from liftnav.images import encode_png
from liftnav.messages import GoalCancel, GoalProgress, PoseCorrections, RGBDFrame, RobotPose, Trajectory
from liftnav.polyline import arclength_m
from liftnav.robot_description import RobotDescription
from liftnav_tools.evaluation import SurfaceDistance
from liftnav_tools.sim.body import Body, BodyLimits, Mode
from liftnav_tools.sim.collision_monitor import CollisionMonitor
from liftnav_tools.sim.export import FRAME_RATE_HZ
from liftnav_tools.sim.pose_drift import DriftingPoses, DriftParams, LoopClosure
from liftnav_tools.sim.render import Renderer, default_intrinsics
from liftnav_tools.sim.world import World
from liftnav_tools.sim.world_edits import WorldEdit, apply_edit, parse_edit

log = logging.getLogger(__name__)

PHYSICS_STEP_S = 0.02
DEPTH_SCALE_PER_M = 1000.0  # millimetres in the depth PNG
MAX_JOIN_S = 1.0  # a trajectory planned from an older pose than this is joined this far in


@dataclass(frozen=True)
class SimRobotSettings:
    robot_id: str = "robot1"
    rate_hz: float = 10.0  # RGB-D and pose
    width_px: int = 320
    height_px: int = 240
    camera_pitch_rad: float = np.deg2rad(-20.0)  # negative: looking down
    robot: RobotDescription = RobotDescription()  # its radius is watched by the collision monitor
    look_around_turns: float = 1.0  # at the start
    # ... then rising this much and turning as much again: the lifter confirms an object seen from 2
    # camera positions (0.25 m cells)
    look_around_rise_m: float = 0.3
    limits: BodyLimits | None = None  # none: the robot description's v_max and a_max
    arrival_tolerance_m: float = 0.15  # arrived: at rest this close to the end of the goal's trajectory
    time_scale: float = 1.0  # simulated seconds per wall-clock second (frames at rate_hz of simulated time)
    drift: DriftParams | None = None  # none: it reports its true poses


@dataclass
class FlownGoal:
    goal_id: str
    end_world_m: np.ndarray  # its trajectory's end
    look_around_at_end: bool = False
    looking_around: bool = False  # the look-around at the end has begun


def start_position(world: World) -> np.ndarray:
    """The first camera station, at the camera path's height: free space in every built-in world."""
    x, y, _ = world.camera_stations[0]
    return np.array([x, y, world.camera_height_m])


class SimRobot:
    def __init__(self, world: World, settings: SimRobotSettings, *, position_m=None, script=()) -> None:
        self.settings = settings
        limits = settings.limits or BodyLimits.of(settings.robot)
        self.body = Body(start_position(world) if position_m is None else position_m, limits=limits)
        self.intrinsics = default_intrinsics(settings.width_px, settings.height_px)
        self.counters = BusCounters()
        self.clock_s = 0.0
        self.frames_published = 0
        self.trajectories_received = 0
        self.edits_applied = 0
        self.odometer_m = 0.0  # the distance the body has flown
        scripted = [  # a +changes world's, on the robot's clock (the share of the world's own run)
            c.edit.model_copy(update={"at_s": c.at_s(world.camera_frames, FRAME_RATE_HZ)}) for c in world.changes
        ]
        self._script: list[WorldEdit] = sorted([*script, *scripted], key=lambda edit: edit.at_s)
        self._lock = threading.Lock()  # the body, the goal and the world, between the subscribers and the loop
        self._set_world(world)
        self.monitor = CollisionMonitor(self._surface, settings.robot.radius_m, people=world.people,
                                        floor_z_m=float(world.bounds_m()[0][2]))  # fmt: skip
        self._goal: FlownGoal | None = None
        self._canceled = False
        self.drifting = None if settings.drift is None else DriftingPoses(settings.drift)
        self.closures: list[LoopClosure] = []  # made, not published yet (run publishes them)
        self._start_height_m = float(self.body.position_m[2])
        if settings.look_around_turns > 0:
            self.body.look_around(settings.look_around_turns, rise_m=settings.look_around_rise_m)
        self.monitor.observe(self.body.position_m, 0.0)

    def _set_world(self, world: World) -> None:
        """The world it renders and is checked against (under the lock, or before the loop runs)."""
        self.world = world
        self.renderer = Renderer(world)
        vertices, triangles, _ = world.mesh_arrays()
        self._surface = SurfaceDistance(vertices, triangles)
        self.labels = world.labels()  # every instance id's label, in every frame (as the dataset readers do)

    def edit(self, edit: WorldEdit) -> int:
        """Changes the world now (the body, the camera and the monitor see it at once); the id of
        the object added or moved. ValueError when the object to move is not there."""
        world, object_id = apply_edit(self.world, edit)
        with self._lock:
            self._set_world(world)
            self.monitor.surface = self._surface
            self.edits_applied += 1
        log.info("world edited at %.1f s: %s (object %d)", self.clock_s, edit.model_dump(exclude_none=True), object_id)
        return object_id

    def on_edit_query(self, query) -> None:
        """The `sim/edit` queryable: one edit (JSON), answered {"object_id": id} or an error sentence."""
        try:
            payload = query.payload.to_bytes() if query.payload is not None else b""
            query.reply(str(query.key_expr), json.dumps({"object_id": self.edit(parse_edit(payload))}).encode())
        except ValueError as exc:
            self.counters.count("dropped", str(query.key_expr))
            log.warning("refused a world edit: %s", exc)
            query.reply_err(str(exc).encode())
        finally:
            query.drop()

    def _error(self) -> np.ndarray:
        """(4, 4) reported = error @ true: the drift now (identity without drift)."""
        return np.eye(4) if self.drifting is None else self.drifting.error

    def on_trajectory(self, _key: str, trajectory: Trajectory) -> None:
        points, times = trajectory.points_world_m.to_array(), trajectory.times_s.to_array()
        with self._lock:
            true_from_reported = np.linalg.inv(self._error())  # planned in its drifted frame: flown in the world
            points = points @ true_from_reported[:3, :3].T + true_from_reported[:3, 3]
            join_at_s = 0.0
            if trajectory.start_stamp_ns is not None and not self.body.at_rest:
                waited_s = (time.time_ns() - trajectory.start_stamp_ns) / 1e9 * self.settings.time_scale
                join_at_s = min(max(waited_s, 0.0), MAX_JOIN_S)
            self.body.follow(points, times, join_at_s=join_at_s)
            self.trajectories_received += 1
            self._goal = FlownGoal(trajectory.goal_id, points[-1], look_around_at_end=trajectory.look_around_at_end)
            self._canceled = False
        then = ", then looking around" if trajectory.look_around_at_end else ""
        log.info("following goal %s's trajectory: %d points, %.1f s, joined at %.2f s%s", trajectory.goal_id,
                 len(points), times[-1], join_at_s, then)  # fmt: skip

    def on_cancel(self, _key: str, cancel: GoalCancel) -> None:
        with self._lock:
            if self._goal is None or self._goal.goal_id != cancel.goal_id:
                return
            self.body.brake()
            self._canceled = True
        log.info("goal %s canceled: braking", cancel.goal_id)

    def progress(self, stamp_ns: int) -> GoalProgress | None:
        """The goal's progress now (None when none is flown); after its arrival or its stop is
        reported once, the goal is done. A goal that ends in a look-around arrives after it."""
        with self._lock:
            goal = self._goal
            if goal is None:
                return None
            body = self.body
            remaining = body.remaining_path()  # along the trajectory while it flies it, else straight to its end
            straight_m = float(np.linalg.norm(goal.end_world_m - body.position_m))
            distance_m = float(arclength_m(remaining)[-1]) if len(remaining) > 1 else straight_m
            state = "executing"
            if body.mode is Mode.IDLE and body.at_rest:
                if self._canceled:
                    state = "stopped"
                elif goal.look_around_at_end and not goal.looking_around:
                    # rising, or sinking when it is up already: the robot stays near the height it explores at
                    rise_m = self.settings.look_around_rise_m
                    if body.position_m[2] > self._start_height_m + rise_m / 2:
                        rise_m = -rise_m
                    body.look_around(self.settings.look_around_turns, rise_m=rise_m)
                    goal.looking_around = True
                elif straight_m <= self.settings.arrival_tolerance_m or goal.looking_around:
                    state = "arrived"  # after a look-around (which rises): where it looked from
            if state != "executing":
                self._goal = None
            error = self._error()
            reported_m = error[:3, :3] @ body.position_m + error[:3, 3]
            return GoalProgress(
                robot_id=self.settings.robot_id, goal_id=goal.goal_id, stamp_ns=stamp_ns, state=state,
                distance_remaining_m=distance_m, eta_s=body.remaining_s(), position_world_m=tuple(reported_m),
            )  # fmt: skip

    def advance(self, seconds: float) -> None:
        """Steps the body by `seconds` of simulated time, the monitor watching every step."""
        while seconds > 1e-9:
            dt_s = min(PHYSICS_STEP_S, seconds)
            with self._lock:
                before = self.body.position_m.copy()
                self.body.step(dt_s)
                position = self.body.position_m.copy()
            self.odometer_m += float(np.linalg.norm(position - before))
            self.clock_s += dt_s
            seconds -= dt_s
            self.monitor.observe(position, self.clock_s)

    def frame(self, stamp_ns: int) -> tuple[RGBDFrame, RobotPose]:
        """What the camera sees now, and the body's pose, as the bus carries them."""
        with self._lock:
            world_from_camera = self.body.world_from_camera(self.settings.camera_pitch_rad)
            world_from_base = self.body.world_from_base()
            velocity = self.body.velocity_mps.copy()
            renderer, labels, clock_s = self.renderer, self.labels, self.clock_s
            reported_camera, reported_base = world_from_camera, world_from_base
            if self.drifting is not None:
                reported_camera, closure = self.drifting.step(self.frames_published, stamp_ns, world_from_camera)
                error = reported_camera @ np.linalg.inv(world_from_camera)
                reported_base, velocity = error @ world_from_base, error[:3, :3] @ velocity
                if closure is not None:
                    self.closures.append(closure)
        rendered = renderer.render(world_from_camera, self.intrinsics, time_s=clock_s)  # its people where they are now
        ok, color = cv2.imencode(".jpg", cv2.cvtColor(rendered.rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 92])
        if not ok:
            raise RuntimeError("the rendered colour image could not be JPEG-encoded")
        depth = np.clip(np.round(rendered.depth_m * DEPTH_SCALE_PER_M), 0, 65535).astype(np.uint16)
        frame = RGBDFrame(
            robot_id=self.settings.robot_id,
            frame_id=self.frames_published,
            stamp_ns=stamp_ns,
            world_from_camera=reported_camera.tolist(),
            intrinsics=self.intrinsics,
            color_encoding="jpeg",
            color=color.tobytes(),
            depth_png=encode_png(depth),
            depth_scale_per_m=DEPTH_SCALE_PER_M,
            instance_png=encode_png(rendered.instance),
            instance_labels=labels,
        )
        pose = RobotPose(
            robot_id=self.settings.robot_id,
            stamp_ns=stamp_ns,
            world_from_base=reported_base.tolist(),
            velocity_world_mps=tuple(velocity),
        )
        return frame, pose

    def status(self) -> dict:
        with self._lock:
            body = self.body
            state = {
                "robot_id": self.settings.robot_id,
                "world": self.world.name,
                "mode": body.mode.value,
                "position_world_m": [round(float(v), 4) for v in body.position_m],
                "speed_mps": round(body.speed_mps, 4),
                "yaw_rad": round(body.yaw_rad, 4),
                "remaining_s": round(body.remaining_s(), 3),
            }
        return state | {
            "clock_s": round(self.clock_s, 3),
            "frames_published": self.frames_published,
            "trajectories_received": self.trajectories_received,
            "world_edits_applied": self.edits_applied,
            "odometer_m": round(self.odometer_m, 3),
            **self.monitor.summary(),
            "bus": self.counters.as_dict(),
        }

    def run(self, session, stop: threading.Event) -> None:
        """Publishes frames and poses at rate_hz of the wall clock until stop is set."""
        robot = self.settings.robot_id
        rgbd_pub, pose_pub = declare_publisher(session, keys.rgbd(robot)), declare_publisher(session, keys.pose(robot))
        progress_pub = declare_publisher(session, keys.goal_progress(robot))
        corrections_pub = declare_publisher(session, keys.pose_corrections(robot))
        declared = [
            rgbd_pub,
            pose_pub,
            progress_pub,
            corrections_pub,
            subscribe(session, keys.trajectory(robot), Trajectory, self.on_trajectory, self.counters),
            subscribe(session, keys.goal_cancel(robot), GoalCancel, self.on_cancel, self.counters),
            session.declare_queryable(keys.sim_edit(robot), self.on_edit_query),
            declare_status(session, "sim-robot", self.status),
            declare_presence(session, "sim-robot"),  # alive in the fleet's services
        ]
        period_s = 1.0 / self.settings.rate_hz / self.settings.time_scale  # of the wall clock
        log.info("simulated robot %s in %s at %s m, %.0f Hz, its clock %.1fx the wall clock's", robot, self.world.name,
                 self.body.position_m.round(2), self.settings.rate_hz, self.settings.time_scale)  # fmt: skip
        try:
            last = time.monotonic()
            while not stop.is_set():
                stamp_ns = time.time_ns()
                frame, pose = self.frame(stamp_ns)
                rgbd_pub.put(frame.encode())
                pose_pub.put(pose.encode())
                if (progress := self.progress(stamp_ns)) is not None:
                    progress_pub.put(progress.encode())
                while self.closures:
                    closure = self.closures.pop(0)
                    corrections = PoseCorrections(robot_id=robot, stamp_ns=stamp_ns, corrections=closure.corrections)
                    corrections_pub.put(corrections.encode())
                    log.info("loop closed at frame %d (back at frame %d): %d keyframe poses corrected, the drift was "
                             "%.3f m", closure.frame_id, closure.with_frame_id, len(closure.corrections),
                             closure.drift_m)  # fmt: skip
                self.frames_published += 1
                now = time.monotonic()
                stop.wait(max(0.0, period_s - (now - last)))
                now = time.monotonic()
                self.advance((now - last) * self.settings.time_scale)
                last = now
                while self._script and self._script[0].at_s <= self.clock_s:
                    self.edit(self._script.pop(0))
        finally:
            for entity in declared:
                entity.undeclare()
