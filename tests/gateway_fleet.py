"""A fleet in this process for the gateway's routes (TestClient): what GatewayBus gives the
handlers, held in memory instead of learnt from the bus. Plans are answered by the planner's own
code (services.planner.replies) on a real grid, so a goal's reply is a real trajectory."""

import contextlib
import time
from dataclasses import dataclass, field

import numpy as np

from liftnav.bus import BusCounters
from liftnav.distance_field import distance_to_obstacles_m
from liftnav.map_grid import RobotMap
from liftnav.messages import MapSlices, ObjectInstance, ObjectList, PlanReply, PlanRequest, RobotPose, Trajectory
from services.gateway.bus_client import ServiceUnavailable
from services.gateway.events import EventHub
from services.planner.grid import GridParams, InflatedGrid
from services.planner.planning import PlannerParams
from services.planner.replies import answer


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
    poses: dict[str, RobotPose] = field(default_factory=dict)
    registries: dict[str, ObjectList] = field(default_factory=dict)
    trajectories: list[Trajectory] = field(default_factory=list)
    cancels: list[tuple[str, str]] = field(default_factory=list)
    plans: list[PlanRequest] = field(default_factory=list)
    service_entries: list[dict] = field(default_factory=list)
    planner: PlannerParams = field(default_factory=PlannerParams)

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

    def registry(self, robot_id: str) -> ObjectList | None:
        return self.registries.get(robot_id)

    def objects(self, robot_id: str, *, label=None, near=None, radius_m=None) -> list[ObjectInstance]:
        if near is not None or radius_m is not None:
            raise NotImplementedError("this fleet filters by label only")
        registry = self.registries.get(robot_id)
        if registry is None:
            raise ServiceUnavailable(f"no lifter of {robot_id} is running: nothing on the bus serves its objects")
        return [o for o in registry.objects if label is None or o.label == label]

    def plan(self, request: PlanRequest) -> PlanReply:
        self.plans.append(request)
        robot_map = self.maps.get(request.robot_id)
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
    """The gateway's app on this fleet, in a TestClient; its navigator and goal store closed after."""
    from fastapi.testclient import TestClient

    from services.gateway.app import create_app

    app = create_app(settings, fleet)
    with TestClient(app) as client:
        yield client
    app.state.navigator.close()
    app.state.goals.close()
