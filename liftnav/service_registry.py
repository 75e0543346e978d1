"""The one list of LiftNav's services: what each is, where it runs, what it does on the bus.

The embedded stack (`liftnav up`, LocalStack), its supervision, the router's access-control list
and the deployment checks all read it. A new service is a `ServiceSpec` here (or, for a service
that lives outside this tree, registered with `register()` or named in `LIFTNAV_EXTRA_SERVICES`,
`module:attribute` of a spec, comma-separated), and a module `python -m` can run. Nothing here
imports a service: a spec names its entry module and settings class as text (a unit test checks
each against the class).
"""

import importlib
import os
from dataclasses import dataclass, field
from typing import Literal

from liftnav import keys

ROBOT = f"{keys.PREFIX}/*"  # any robot's namespace


@dataclass(frozen=True)
class BusUse:
    publishes: tuple[str, ...] = ()
    subscribes: tuple[str, ...] = ()
    serves: tuple[str, ...] = ()  # queryables
    queries: tuple[str, ...] = ()
    watches_every_service: bool = False  # asks the presence tokens of all (the fleet view)


@dataclass(frozen=True)
class ServiceSpec:
    name: str
    module: str  # `python -m` runs it
    settings: str  # "module:Class" of its pydantic settings
    env_prefix: str  # its settings' environment prefix
    placement: Literal["CPU", "GPU"]  # where the deployment puts it
    per_robot: bool  # one per robot (its ROBOT_ID set), or one for the fleet
    bus: BusUse
    state: dict[str, str] = field(default_factory=dict)  # setting -> path in the state folder ({robot})
    serves_http: bool = False  # the REST API and dashboard: its port and tokens come from the stack
    on_demand: bool = False  # started only when asked for (e.g. the ROS 2 bridge: for a robot that runs ROS 2)


BUILT_IN = (
    ServiceSpec(
        name="mapper",
        module="services.mapper",
        settings="services.mapper.settings:MapperSettings",
        env_prefix="MAPPER_",
        placement="GPU",
        per_robot=True,
        bus=BusUse(
            publishes=(f"{ROBOT}/map/slices", f"{ROBOT}/map/depth", f"{ROBOT}/map/people", f"{ROBOT}/map/moving"),
            # detections: people kept out; pose/corrections: a SLAM system's revised poses (keyframes.py)
            subscribes=(f"{ROBOT}/rgbd", f"{ROBOT}/detections", f"{ROBOT}/pose/corrections"),
            serves=(f"{ROBOT}/map/slices", f"{ROBOT}/map/depth", f"{ROBOT}/map/snapshot", f"{ROBOT}/map/view"),
        ),
        state={"MAPPER_SNAPSHOT_DIR": "mapper-{robot}"},
    ),
    ServiceSpec(
        name="detector",
        module="services.detector",
        settings="services.detector.settings:DetectorSettings",
        env_prefix="DETECTOR_",
        placement="GPU",
        per_robot=False,
        bus=BusUse(publishes=(f"{ROBOT}/detections",), subscribes=(f"{ROBOT}/rgbd",)),
    ),
    ServiceSpec(
        name="lifter",
        module="services.lifter",
        settings="services.lifter.settings:LifterSettings",
        env_prefix="LIFTER_",
        placement="CPU",
        per_robot=True,
        bus=BusUse(
            publishes=(f"{ROBOT}/objects", f"{ROBOT}/objects/changes"),
            subscribes=(f"{ROBOT}/detections", f"{ROBOT}/map/depth", f"{ROBOT}/pose/corrections"),
            serves=(f"{ROBOT}/objects", f"{ROBOT}/objects/history"),
        ),
        state={"LIFTER_REGISTRY_PATH": "registry-{robot}.sqlite"},
    ),
    ServiceSpec(
        name="planner",
        module="services.planner",
        settings="services.planner.settings:PlannerSettings",
        env_prefix="PLANNER_",
        placement="CPU",
        per_robot=False,
        bus=BusUse(
            subscribes=(f"{ROBOT}/map/slices", f"{ROBOT}/objects", f"{ROBOT}/map/people", f"{ROBOT}/map/moving"),
            serves=(f"{ROBOT}/plan", f"{ROBOT}/plan/check"),
            queries=(f"{ROBOT}/map/slices",),
        ),
    ),
    ServiceSpec(
        name="navigator",
        module="services.navigator",
        settings="services.navigator.settings:NavigatorSettings",
        env_prefix="NAVIGATOR_",
        placement="CPU",
        per_robot=False,
        bus=BusUse(
            publishes=(f"{ROBOT}/trajectory", f"{ROBOT}/goal/cancel", f"{ROBOT}/goal/state"),
            subscribes=(
                f"{ROBOT}/pose",
                f"{ROBOT}/objects",
                f"{ROBOT}/map/slices",
                f"{ROBOT}/map/people",
                f"{ROBOT}/goal/progress",
            ),
            serves=(f"{ROBOT}/navigate", f"{ROBOT}/navigate/cancel", f"{ROBOT}/goals"),
            queries=(f"{ROBOT}/plan", f"{ROBOT}/plan/check"),
        ),
        state={"NAVIGATOR_GOALS_PATH": "goals.sqlite"},
    ),
    ServiceSpec(
        name="gateway",
        module="services.gateway",
        settings="services.gateway.settings:GatewaySettings",
        env_prefix="GATEWAY_",
        placement="CPU",
        per_robot=False,
        bus=BusUse(
            # rgbd: the dashboard's camera, subscribed to only while watched (services/gateway/camera.py)
            subscribes=(
                f"{ROBOT}/pose",
                f"{ROBOT}/objects",
                f"{ROBOT}/map/slices",
                f"{ROBOT}/goal/state",
                f"{ROBOT}/rgbd",
                f"{ROBOT}/objects/changes",
            ),  # fmt: skip
            queries=(
                f"{ROBOT}/objects",
                f"{ROBOT}/objects/history",
                f"{ROBOT}/plan",
                f"{ROBOT}/navigate",
                f"{ROBOT}/navigate/cancel",
                f"{ROBOT}/goals",
                f"{ROBOT}/map/slices",
                f"{ROBOT}/map/snapshot",
                f"{ROBOT}/map/view",
                f"{ROBOT}/gs/render",
                f"{ROBOT}/gs/ply",
                keys.STATUS_ALL,
            ),
            serves=(f"{ROBOT}/goals/ask",),  # the ROS 2 bridge's NavigateToObject goals
            watches_every_service=True,
        ),
        serves_http=True,
    ),
    ServiceSpec(
        name="ros2bridge",
        module="services.ros2bridge",
        settings="services.ros2bridge.settings:Ros2BridgeSettings",
        env_prefix="ROS2BRIDGE_",
        placement="CPU",
        per_robot=True,
        bus=BusUse(
            publishes=(f"{ROBOT}/rgbd", f"{ROBOT}/pose", f"{ROBOT}/pose/corrections"),
            subscribes=(f"{ROBOT}/trajectory", f"{ROBOT}/objects", f"{ROBOT}/map/slices", f"{ROBOT}/goal/state"),
            queries=(f"{ROBOT}/goals/ask", f"{ROBOT}/navigate/cancel", f"{ROBOT}/goals"),  # NavigateToObject
        ),
        on_demand=True,
    ),
    ServiceSpec(
        name="splatter",
        module="services.splatter",
        settings="services.splatter.settings:SplatterSettings",
        env_prefix="SPLATTER_",
        placement="GPU",
        per_robot=True,
        bus=BusUse(
            subscribes=(f"{ROBOT}/rgbd", f"{ROBOT}/detections"),  # detections: people kept out of the splat
            serves=(f"{ROBOT}/gs/render", f"{ROBOT}/gs/snapshot", f"{ROBOT}/gs/ply"),
        ),
        state={"SPLATTER_SNAPSHOT_PATH": "splat-{robot}.ply"},
        on_demand=True,  # a robot without a GPU need not carry it: liftnav up --with splatter, compose profile splat
    ),
)
PLAYER = BusUse(publishes=(f"{ROBOT}/rgbd", f"{ROBOT}/pose", f"{ROBOT}/pose/corrections"))  # a robot, or `liftnav play`

_registered: dict[str, ServiceSpec] = {spec.name: spec for spec in BUILT_IN}
_extras_loaded = False


def register(spec: ServiceSpec) -> ServiceSpec:
    """Adds a service; its name must be new (and not `player`, the robot's role on the bus)."""
    if spec.name in _registered and _registered[spec.name] != spec:
        raise ValueError(f"a service named {spec.name!r} is registered already")
    if spec.name == "player" or not spec.name.isidentifier():
        raise ValueError(f"{spec.name!r} cannot name a service: use a Python identifier other than 'player'")
    _registered[spec.name] = spec
    return spec


def unregister(name: str) -> None:
    """Removes a service registered with register(); LiftNav's own stay."""
    if any(s.name == name for s in BUILT_IN):
        raise ValueError(f"{name!r} is one of LiftNav's own services")
    _registered.pop(name, None)


def _load_extras() -> None:
    """The specs named in LIFTNAV_EXTRA_SERVICES ("module:attribute,..."), once per process."""
    global _extras_loaded
    if _extras_loaded:
        return
    _extras_loaded = True
    for entry in filter(None, (e.strip() for e in os.environ.get("LIFTNAV_EXTRA_SERVICES", "").split(","))):
        module, _, attribute = entry.partition(":")
        spec = getattr(importlib.import_module(module), attribute or "SPEC", None)
        if not isinstance(spec, ServiceSpec):
            raise ValueError(f"LIFTNAV_EXTRA_SERVICES names {entry!r}, which is not a liftnav ServiceSpec")
        register(spec)


def services() -> dict[str, ServiceSpec]:
    """Every service, built-in ones first, in the order they start."""
    _load_extras()
    return dict(_registered)


def default_services() -> tuple[str, ...]:
    """The services a stack runs unless told which: all but the on-demand ones."""
    return tuple(name for name, s in services().items() if not s.on_demand)


def spec(name: str) -> ServiceSpec:
    known = services()
    if name not in known:
        raise ValueError(f"unknown service {name!r}; LiftNav has {', '.join(known)}")
    return known[name]


def bus_uses() -> dict[str, BusUse]:
    """Each service's use of the bus, and the player's."""
    return {name: s.bus for name, s in services().items()} | {"player": PLAYER}
