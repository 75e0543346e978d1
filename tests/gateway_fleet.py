"""A fleet in this process for the gateway's routes (TestClient) and the navigator: what GatewayBus
gives the handlers and NavigatorBus the navigator, held in memory instead of learnt from the bus.
Plans and trajectory checks are answered by the planner's own code (services.planner.replies,
trajectory_check) on a real grid, so a goal's reply is a real trajectory; goals are the real
navigator's (services.navigator.navigator), in this process."""

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np

from liftnav.bus import BusCounters
from liftnav.bus_queries import QueryRefused, ServiceUnavailable
from liftnav.distance_field import distance_to_obstacles_m
from liftnav.goal_record import GoalCancelRequest, GoalRecord, GoalReply, NavigateRequest
from liftnav.map_grid import RobotMap
from liftnav.messages import (
    MapSlices,
    ObjectChange,
    ObjectInstance,
    ObjectList,
    PlanReply,
    PlanRequest,
    RobotPose,
    Trajectory,
    TrajectoryCheck,
    TrajectoryCheckReply,
)
from services.gateway.events import EventHub
from services.navigator.goal_store import GoalStore
from services.navigator.navigator import Navigator
from services.navigator.settings import MissionParams
from services.planner.grid import GridParams, InflatedGrid
from services.planner.people import PeopleAround, with_people
from services.planner.planning import PlannerParams
from services.planner.replies import answer
from services.planner.trajectory_check import check_trajectory


class HeldMaps:
    """The part of MapFollower the gateway reads: the current map of each robot."""

    def __init__(self) -> None:
        self.maps: dict[str, RobotMap] = {}
        self.stamps_ns: dict[str, int] = {}

    def get(self, robot_id: str) -> RobotMap | None:
        return self.maps.get(robot_id)

    held = get

    def stamp_ns(self, robot_id: str) -> int | None:
        return self.stamps_ns.get(robot_id)

    def frames_through_ns(self, robot_id: str) -> int | None:
        return self.stamps_ns.get(robot_id)  # a map made here holds every frame up to its making

    def robots(self) -> list[str]:
        return sorted(self.maps)


@dataclass
class InProcessFleet:
    plan_timeout_s: float = 2.0
    events: EventHub = field(default_factory=EventHub)
    counters: BusCounters = field(default_factory=BusCounters)
    maps: HeldMaps = field(default_factory=HeldMaps)
    people: PeopleAround = field(default_factory=PeopleAround)  # what the mappers say of people (on_people)
    poses: dict[str, RobotPose] = field(default_factory=dict)
    registries: dict[str, ObjectList] = field(default_factory=dict)
    histories: dict[tuple[str, int], list[ObjectChange]] = field(default_factory=dict)  # changed()'s
    trajectories: list[Trajectory] = field(default_factory=list)
    cancels: list[tuple[str, str]] = field(default_factory=list)
    plans: list[PlanRequest] = field(default_factory=list)
    service_entries: list[dict] = field(default_factory=list)
    planner: PlannerParams = field(default_factory=PlannerParams)
    mission: MissionParams = field(default_factory=MissionParams)
    navigator: Navigator | None = None  # start_navigator()'s
    goal_store: GoalStore | None = None
    # per goal, its record's steps: (status, replans, frontiers visited) each time one changes
    steps: dict[str, list[tuple[str, int, int | None]]] = field(default_factory=dict)

    def statuses(self, goal_id: str) -> list[str]:
        """The goal's statuses so far, one per step (a replan or a frontier is a step of its own)."""
        return [status for status, _, _ in self.steps.get(goal_id, [])]

    def start_navigator(self) -> Navigator:
        self.goal_store = GoalStore(on_change=self._record_changed)
        self.navigator = Navigator(self, self.goal_store, self.mission, plan_timeout_s=self.plan_timeout_s)
        return self.navigator

    def close(self) -> None:
        if self.navigator is not None:
            self.navigator.close()
            self.goal_store.close()

    def _record_changed(self, record: GoalRecord) -> None:  # as GatewayBus hears keys.goal_state
        step = (str(record.status), record.replans, record.frontiers_visited)
        steps = self.steps.setdefault(record.goal_id, [])
        if not steps or steps[-1] != step:
            steps.append(step)
        self.on_goal(record)
        self.events.publish("goal", record.model_dump(mode="json"))

    def on_goal(self, record: GoalRecord) -> None:
        """The app's (its plan metrics), as on GatewayBus."""

    # What the bus would have brought (each also an event, as GatewayBus publishes them).
    def service_up(self, name: str, status: dict) -> None:
        """A service on the bus, as its presence and status answer say."""
        self.service_entries.append({"service": name, "instance": f"host-{len(self.service_entries) + 1}",
                                     "alive": True, "status": status})  # fmt: skip

    def robot_at(self, robot_id: str, position_m) -> None:
        pose = np.eye(4)
        pose[:3, 3] = position_m
        self.poses[robot_id] = RobotPose(robot_id=robot_id, stamp_ns=time.time_ns(), world_from_base=pose.tolist())
        self.events.publish("pose", {"robot_id": robot_id, "position": list(position_m), "stamp_ns": 0})

    def mapped(self, robot_id: str, states: np.ndarray, cell_size_m: float = 0.05, version: int = 1) -> None:
        obstacles = (states == MapSlices.OCCUPIED) | (states == MapSlices.UNKNOWN)  # as the mapper's grid
        distance = distance_to_obstacles_m(obstacles, cell_size_m, 2.0).astype(np.float32)
        self.maps.maps[robot_id] = RobotMap(version, np.zeros(3), cell_size_m, states, distance, 2.0, True)
        self.maps.stamps_ns[robot_id] = time.time_ns()

    def objects_seen(self, robot_id: str, objects: list[ObjectInstance], version: int = 1) -> None:
        self.registries[robot_id] = ObjectList(robot_id=robot_id, version=version, objects=objects)

    def changed(self, change: ObjectChange) -> None:
        """An object's change, as the lifter records it."""
        self.histories.setdefault((change.robot_id, change.object_id), []).append(change)

    # GatewayBus's interface, as the handlers use it.
    def robots(self) -> dict[str, RobotPose]:
        return dict(self.poses)

    def mean_height_m(self, robot_id: str) -> float | None:
        pose = self.poses.get(robot_id)  # this fleet's robots stand still
        return None if pose is None else pose.world_from_base[2][3]

    def position_of(self, robot_id: str) -> np.ndarray | None:
        pose = self.poses.get(robot_id)
        return None if pose is None else np.asarray(pose.world_from_base)[:3, 3]

    def state_of(self, robot_id: str) -> tuple[np.ndarray, np.ndarray | None, int]:
        pose = self.poses[robot_id]  # this fleet's robots stand still
        return np.asarray(pose.world_from_base)[:3, 3], np.zeros(3), pose.stamp_ns

    def wait_at_rest(self, robot_id: str, *, timeout_s: float) -> bool:
        return True  # this fleet's robots stand still

    def map_version(self, robot_id: str) -> int | None:
        robot_map = self.maps.get(robot_id)
        return None if robot_map is None else robot_map.version

    def people_stamp_ns(self, robot_id: str) -> int | None:
        seen = self.people.seen(robot_id)
        return None if seen is None else seen.stamp_ns

    def _map_with_people(self, robot_id: str) -> RobotMap | None:
        """The robot's map as the planner plans on it: with the people seen lately burned in."""
        robot_map, seen = self.maps.get(robot_id), self.people.seen(robot_id)
        return robot_map if robot_map is None or seen is None else with_people(robot_map, seen)

    def check(self, request: TrajectoryCheck) -> TrajectoryCheckReply:
        return check_trajectory(request, self._map_with_people(request.robot_id), self.planner.grid.robot_radius_m)

    # The navigator's queries, as GatewayBus makes them.
    def navigate(self, request: NavigateRequest) -> GoalReply:
        return self.navigator.navigate(request)

    def cancel_goal(self, robot_id: str, goal_id: str) -> GoalReply:
        return self.navigator.cancel(GoalCancelRequest(robot_id=robot_id, goal_id=goal_id))

    def goals(self, robot_id: str, *, goal_id: str | None = None) -> list[GoalRecord]:
        return [g for g in self.goal_store.for_robot(robot_id) if goal_id is None or g.goal_id == goal_id]

    def registry(self, robot_id: str) -> ObjectList | None:
        return self.registries.get(robot_id)

    def objects(self, robot_id: str, *, label=None, near=None, radius_m=None) -> list[ObjectInstance]:
        if near is not None or radius_m is not None:
            raise NotImplementedError("this fleet filters by label only")
        registry = self.registries.get(robot_id)
        if registry is None:
            raise ServiceUnavailable(f"no lifter of {robot_id} is running: nothing on the bus serves its objects")
        return [o for o in registry.objects if label is None or o.label == label]

    def object_history(self, robot_id: str, object_id: int) -> list[ObjectChange]:
        if (robot_id, object_id) not in self.histories:  # the lifter's sentence (services/lifter/service.py)
            raise QueryRefused(f"robot {robot_id!r} never held object {object_id}")
        return self.histories[(robot_id, object_id)]

    def plan(self, request: PlanRequest) -> PlanReply:
        self.plans.append(request)
        robot_map = self._map_with_people(request.robot_id)
        mapped = None
        if robot_map is not None:
            grid = InflatedGrid(
                robot_map.states, robot_map.distance_m, robot_map.origin_world_m, robot_map.cell_size_m, GridParams()
            )
            mapped = (robot_map.version, grid)
        registry = self.registries.get(request.robot_id)
        by_id = {} if registry is None else {o.id: o for o in registry.objects}
        started = time.monotonic()
        return answer(request, mapped, by_id, self.planner, started_s=started, deadline_s=started + 2.0)

    def publish_trajectory(self, trajectory: Trajectory) -> None:
        self.trajectories.append(trajectory)

    def publish_cancel(self, robot_id: str, goal_id: str) -> None:
        self.cancels.append((robot_id, goal_id))

    def services(self, timeout_s: float = 1.0) -> list[dict]:
        return list(self.service_entries)

    def snapshot(self, robot_id: str, timeout_s: float = 30.0) -> str:
        raise ServiceUnavailable(f"no mapper of {robot_id} is running")


class PlannerDown(InProcessFleet):
    """The same fleet with no planner on the bus."""

    def plan(self, request: PlanRequest) -> PlanReply:
        raise ServiceUnavailable("no planner is running: nothing on the bus serves liftnav/v1/robot1/plan")


@contextlib.contextmanager
def app_client(fleet: InProcessFleet, settings):
    """The gateway's app on this fleet (its navigator started), in a TestClient; closed after."""
    from fastapi.testclient import TestClient

    from services.gateway.app import create_app

    fleet.start_navigator()
    app = create_app(settings, fleet)
    try:
        with TestClient(app) as client:
            yield client
    finally:
        fleet.close()
