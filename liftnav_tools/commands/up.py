"""liftnav up: every service locally, a world or dataset played (or a live ROS 2 robot bridged),
REST served."""

import signal
import threading
from pathlib import Path

from liftnav_tools.commands.arguments import (
    IN_STEP_HELP,
    RECORDING_UP_HELP,
    WORLD_FOLDER_UP_HELP,
    add_bag_arguments,
    add_camera_arguments,
    add_up_axis_argument,
    bag_topics,
    camera_overrides,
)


def _dataset_service_env(args, robot: str, source: Path) -> dict[str, dict[str, str]]:
    """Mapper bounds that hold what the recording's depth reaches (said on stdout), unless
    MAPPER_BOUNDS_MIN_M / MAX_M are set: the default -10..10 m would cut a larger floor."""
    import json
    import os

    import numpy as np

    from liftnav.depth_range import DEPTH_MAX_M
    from liftnav_tools.datasets import open_dataset
    from liftnav_tools.datasets.extent import depth_extent_m

    if "MAPPER_BOUNDS_MIN_M" in os.environ or "MAPPER_BOUNDS_MAX_M" in os.environ:
        print(f"{robot}: mapper bounds from MAPPER_BOUNDS_MIN_M / MAX_M, as set", flush=True)
        return {}
    frames = open_dataset(source, camera_overrides(args), args.up_axis, bag_topics(args))
    depth_max_m = float(os.environ.get("MAPPER_DEPTH_MAX_M", DEPTH_MAX_M))  # what the mapper will fuse
    low, high = (np.round(corner, 2).tolist() for corner in depth_extent_m(frames, depth_max_m))
    print(f"{robot}: mapper bounds from the data's depth: {low} .. {high} m "
          "(set MAPPER_BOUNDS_MIN_M / MAX_M to choose them)", flush=True)  # fmt: skip
    bounds = {"MAPPER_BOUNDS_MIN_M": json.dumps(low), "MAPPER_BOUNDS_MAX_M": json.dumps(high)}
    return {"mapper": bounds}


def _ros2_robots(args, robots: list[str]) -> dict[str, tuple[None, dict, str, str]]:
    """A live ROS 2 robot per --ros2 endpoint: nothing is played, services/ros2bridge brings its
    camera and tf; the mapper's bounds are its defaults (how far the robot will go is not known
    before it streams), said on stdout."""
    import json
    import os

    from liftnav_tools.state_layout import LIVE_ROBOT_KEY
    from services.mapper.settings import MapperSettings

    fleet = {}
    for robot, endpoint in zip(robots, args.ros2):
        if endpoint == "bus":  # the robot's own session joins LiftNav's bus
            bridge, where = {}, "on LiftNav's bus"
        else:
            bridge = {"ROS2BRIDGE_ROS_ZENOH__MODE": "client", "ROS2BRIDGE_ROS_ZENOH__CONNECT": json.dumps([endpoint])}
            where = f"at {endpoint}"
        fleet[robot] = (None, {"ros2bridge": bridge}, LIVE_ROBOT_KEY, f"the ROS 2 robot {robot} ({where})")
    if "MAPPER_BOUNDS_MIN_M" not in os.environ and "MAPPER_BOUNDS_MAX_M" not in os.environ:
        defaults = MapperSettings()
        low, high = defaults.bounds_min_m, defaults.bounds_max_m
        print(f"mapper bounds: {list(low)} .. {list(high)} m, the mapper's default, for what a live robot will map "
              "(set MAPPER_BOUNDS_MIN_M / MAX_M for a larger floor)", flush=True)  # fmt: skip
    return fleet


def _fleet(args) -> dict[str, tuple[Path | None, dict, str, str]]:
    """robot -> (dataset directory, or with --sim-robot the World it flies in, or None for a live
    ROS 2 robot; its services' settings; its source's state key; the source in words) from
    --world/--dataset/--ros2 and --robot."""
    from liftnav_tools.sim.cache import rendered_world, world_service_env
    from liftnav_tools.state_layout import recording_key, world_key

    sources = args.dataset or args.world or args.ros2 or ["demo"]
    robots = args.robot or [f"robot{i + 1}" for i in range(len(sources))]
    if len(robots) != len(sources):
        raise ValueError(f"give one --robot per world, dataset or ROS 2 robot: {len(robots)} robots for "
                         f"{len(sources)} sources")  # fmt: skip
    if len(set(robots)) != len(robots):
        raise ValueError(f"robot names must differ: {robots}")
    if args.sim_robot and (args.dataset or args.ros2):
        given = "--dataset" if args.dataset else "--ros2"
        raise ValueError(f"--sim-robot flies a simulated robot in a world: give --world, not {given}")
    if args.ros2:
        return _ros2_robots(args, robots)
    if args.dataset:
        return {
            robot: (Path(source), _dataset_service_env(args, robot, Path(source)), recording_key(Path(source)),
                    f"the recording {source}")
            for robot, source in zip(robots, sources)
        }  # fmt: skip
    from liftnav_tools.sim.worlds import build_world

    fleet = {}
    for robot, name in zip(robots, sources):  # a world folder's mesh may say its up axis: --up-axis
        world = build_world(name, up_axis=None if args.up_axis == "auto" else args.up_axis)
        source = world if args.sim_robot else rendered_world(world)
        fleet[robot] = (source, world_service_env(world), world_key(world), f"the world {name}")
    return fleet


def _state_layout(args, fleet):
    """The state folders of this run (None: --state-dir ''), each robot's said on stdout: what it
    resumes or that it starts fresh; an older LiftNav's state set aside, said too."""
    from liftnav_tools.state_layout import describe, set_aside_legacy, state_layout

    if not args.state_dir:
        print("no state is kept (--state-dir ''): every service starts empty and saves nothing", flush=True)
        return None
    root = Path(args.state_dir).resolve()  # the caller's, not the services' cwd
    root.mkdir(parents=True, exist_ok=True)
    moved = set_aside_legacy(root)
    if moved is not None:
        print(f"{root} held state from before it was kept per robot and source, of no known source: "
              f"moved it to {moved} (nothing was deleted)", flush=True)  # fmt: skip
    layout = state_layout(root, {robot: key for robot, (_, _, key, _) in fleet.items()})
    for robot, (_, _, _, words) in fleet.items():
        print(f"{robot}: {describe(layout.by_robot[robot], words)}", flush=True)
    return layout


def _robot_stream(args, session, robot: str, source, stop: threading.Event):
    """(the thread that feeds a robot's services until stop, its SimRobot or None): its simulated
    robot (--sim-robot), or a player of its world's rendered frames or its dataset; (None, None)
    for a live ROS 2 robot, which feeds them itself through the bridge."""
    from liftnav.robot_description import RobotFleet
    from liftnav_tools.datasets import open_dataset
    from liftnav_tools.play import play
    from liftnav_tools.sim.robot import SimRobot, SimRobotSettings

    if args.ros2:
        return None, None
    if args.sim_robot:
        description = RobotFleet().description_for(robot)  # ROBOT_*, as the services read them
        sim = SimRobot(source, SimRobotSettings(robot_id=robot, rate_hz=args.rate_hz, robot=description))
        return threading.Thread(target=sim.run, args=(session, stop), daemon=True, name=f"sim-robot {robot}"), sim
    # a rendered world is z up already; a recording's up axis is --up-axis
    dataset = open_dataset(source, camera_overrides(args), args.up_axis if args.dataset else "z", bag_topics(args))
    kwargs = {"robot_id": robot, "rate_hz": args.rate_hz, "loops": args.loops, "stop": stop,
              "in_step_with_mapper": args.in_step}  # fmt: skip
    return threading.Thread(target=play, args=(session, dataset), kwargs=kwargs, daemon=True), None


def _up(args) -> None:
    import json
    import os

    from liftnav.service_registry import default_services, services
    from liftnav_tools.stack import LocalStack

    on_demand = sorted(name for name, s in services().items() if s.on_demand)
    unknown = sorted(set(args.with_services or ()) - set(on_demand))
    if unknown:
        raise ValueError(f"--with takes the on-demand services ({', '.join(on_demand)}), not {', '.join(unknown)}")
    fleet = _fleet(args)
    bridged = ["ros2bridge"] if args.ros2 else []  # a live ROS 2 robot comes in through it
    layout = _state_layout(args, fleet)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    with LocalStack(
        robots={robot: env for robot, (_, env, _, _) in fleet.items()},
        http_port=args.port,
        log_dir=Path(args.log_dir),
        state_dir=None if layout is None else layout.shared,
        robot_state_dirs=None if layout is None else layout.by_robot,
        topology="router" if args.router else "mesh",
        token=args.token or os.environ.get("LIFTNAV_TOKEN") or None,
        supervise=True,
        services=default_services() + tuple(dict.fromkeys([*(args.with_services or ()), *bridged])),
        planner_shards=args.planners,
    ) as stack:
        topology = f"router on {stack.endpoint('control')}" if args.router else "peer mesh"
        for instance, sentences in stack.set_aside_at_start().items():  # kept, named, and not in the way
            for sentence in sentences:
                print(f"liftnav: {instance}: {sentence}", flush=True)
        for sentence in stack.start_failures.values():  # the traceback, if any, in that service's log only
            print(f"liftnav: {sentence}; the rest serve without it", flush=True)
        if "gateway" in stack.start_failures:  # nothing serves at the URL: no link to it
            print(f"LiftNav is up without its gateway (robots {', '.join(fleet)}, {topology}): no REST API or "
                  "dashboard; Ctrl-C, change what it says, start again", flush=True)  # fmt: skip
        else:
            print(
                f"LiftNav is up: {stack.base_url}/ (robots {', '.join(fleet)}, {topology}); Ctrl-C stops it\n"
                f"  write token (goals):  {stack.token}\n"
                f"  dashboard, read-only: {stack.base_url}/?token={stack.read_token}\n"
                f"  e.g. curl -H 'Authorization: Bearer {stack.token}' -H 'Content-Type: application/json' "
                f'-d \'{{"query": "go to the tv"}}\' {stack.base_url}/v1/robots/{next(iter(fleet))}/goals',
                flush=True,
            )
        streams = {robot: _robot_stream(args, stack.session, robot, src, stop) for robot, (src, *_) in fleet.items()}
        players = [player for player, _ in streams.values() if player is not None]
        for player in players:
            player.start()
        if args.ros2:  # what the bridge waits for
            for robot, (_, _, _, words) in fleet.items():
                print(f"{robot}: waiting for {words}: its camera, camera info and tf (ROS2BRIDGE_* for its topics "
                      "and frames)", flush=True)  # fmt: skip
        while not stop.wait(0.5):  # the supervisor restarts a service that dies
            pass
        for player in players:
            player.join(timeout=2)
    for robot, (_, sim) in streams.items():  # where each simulated robot ended, and its ground-truth contacts
        if sim is not None:
            print(f"simulated robot {robot}: {json.dumps(sim.status())}")
    print("LiftNav stopped")


def add_to(commands) -> None:
    up = commands.add_parser(
        "up", help="run every service locally, play a world or dataset (or bridge a live ROS 2 robot), serve REST"
    )
    source = up.add_mutually_exclusive_group()
    source.add_argument("--world", action="append", help="a world per robot (repeat for a fleet); default demo")
    source.add_argument("--dataset", action="append", help="a dataset per robot (repeat for a fleet)")
    source.add_argument(
        "--ros2", action="append", metavar="ENDPOINT",
        help="a live ROS 2 robot per endpoint of its Zenoh router (rmw_zenoh's, or zenoh-bridge-ros2dds'), e.g. "
        "tcp/192.168.1.20:7447, or 'bus' for a robot whose own session joins LiftNav's bus: services/ros2bridge "
        "brings its camera and tf in (ROS2BRIDGE_* settings), nothing is played, and its state is the robot's own",
    )  # fmt: skip
    up.add_argument("--port", type=int, default=8000)
    up.add_argument(
        "--with", dest="with_services", action="append", metavar="SERVICE",
        help="also run an on-demand service, supervised like the rest: splatter (the Gaussian splat), ros2bridge",
    )  # fmt: skip
    up.add_argument("--robot", action="append", help="robot names in order (default robot1, robot2, ...)")
    up.add_argument(
        "--planners", type=int, default=1, help="planner processes, the robots dealt among them (a fleet's shards)"
    )
    up.add_argument("--rate-hz", type=float, default=10.0)
    up.add_argument("--loops", type=int, default=1)
    up.add_argument("--in-step", action="store_true", help=IN_STEP_HELP)
    up.add_argument(
        "--sim-robot", action="store_true",
        help="a simulated robot per world (liftnav sim robot) instead of the world's rendered frames: it looks "
        "around, then flies the trajectories the gateway publishes for it",
    )  # fmt: skip
    add_camera_arguments(up)
    add_up_axis_argument(up, f"{RECORDING_UP_HELP}; {WORLD_FOLDER_UP_HELP}")
    add_bag_arguments(up)
    up.add_argument("--log-dir", default="out/logs")
    up.add_argument(
        "--state-dir", default="out/state",
        help="maps, objects and goals, kept per robot and per world or recording, resumed when the same one is "
        "up again ('' for none)",
    )  # fmt: skip
    up.add_argument(
        "--token", help="the gateway's write token (default: $LIFTNAV_TOKEN, else a new one, printed at start)"
    )
    up.add_argument(
        "--router",
        action="store_true",
        help="the deployment's topology: a Python router session in place of zenohd, every service its client",
    )
    up.set_defaults(func=_up)
