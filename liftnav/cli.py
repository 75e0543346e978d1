"""The `liftnav` command: worlds, playback, the embedded stack, the demo."""

import argparse
import logging
import signal
import sys
import threading
from pathlib import Path

# Each command imports what it uses, in its function: `liftnav --help` loads no Zenoh, NumPy or Open3D.


IN_STEP_HELP = (
    "each frame once the robot's mapper has fused the one before (as fast as it takes them), stamped as a "
    "recording at --rate-hz"
)


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is not a positive whole number")
    return value


def _positive_float(text: str) -> float:
    value = float(text)
    if not value > 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"{text} is not a positive number")
    return value


def _camera_overrides(args):
    from liftnav.datasets import CameraOverrides

    return CameraOverrides(
        intrinsics_file=Path(args.intrinsics) if args.intrinsics else None, depth_scale_per_m=args.depth_scale
    )


def _add_camera_arguments(parser) -> None:
    parser.add_argument(
        "--intrinsics",
        default="",
        help="the camera's intrinsics (Open3D's PinholeCameraIntrinsic JSON, NICE-SLAM's cam_params.json, or "
        "width/height/fx/fy/cx/cy), over any file in the dataset's folder or its parent",
    )
    parser.add_argument(
        "--depth-scale", type=_positive_float, default=None, help="depth image units per metre, over the layout's own"
    )


RECORDING_UP_HELP = "the recording's up axis; auto: found on the floor in the first frames (default)"
WORLD_FOLDER_UP_HELP = "a world folder's mesh up axis, over its world.json (auto: world.json's, else z)"


def _add_up_axis_argument(parser, help_text: str) -> None:
    from liftnav.gravity import UP_AXIS_CHOICES

    parser.add_argument("--up-axis", choices=UP_AXIS_CHOICES, default="auto", help=help_text)


def _add_bag_arguments(parser) -> None:
    group = parser.add_argument_group("ROS bags (.bag, .mcap, rosbag2 folders): topics found by type unless named")
    group.add_argument("--rgb", default="", help="colour topic (sensor_msgs/Image or CompressedImage)")
    group.add_argument("--depth", default="", help="depth topic (sensor_msgs/Image 16UC1 mm or 32FC1 m)")
    group.add_argument("--camera-info", default="", help="sensor_msgs/CameraInfo topic")
    group.add_argument("--odom", default="", help="poses from this nav_msgs/Odometry topic instead of /tf")
    group.add_argument("--world-frame", default="map", help="the tf frame poses are given in (default map)")
    group.add_argument("--camera-frame", default="", help="the camera's tf frame (default: the images' frame_id)")
    group.add_argument("--pair-tolerance-ms", type=_positive_float, default=20.0, help="colour/depth/pose pairing")


def _bag_topics(args):
    from liftnav.datasets import BagTopics

    return BagTopics(
        rgb=args.rgb, depth=args.depth, camera_info=args.camera_info, odom=args.odom, world_frame=args.world_frame,
        camera_frame=args.camera_frame, tolerance_ms=args.pair_tolerance_ms,
    )  # fmt: skip


def _world_export(args) -> None:
    from liftnav.sim.export import export_world
    from liftnav.sim.stations import survey
    from liftnav.sim.worlds import build_world

    world = build_world(args.name, up_axis=None if args.up_axis == "auto" else args.up_axis)
    frames = args.frames or world.camera_frames
    if args.format == "replica":
        out = export_world(world, Path(args.dir), n_frames=frames, width_px=args.width, height_px=args.height)
    else:
        from liftnav.sim.bag_export import export_bag
        from liftnav.sim.cache import rendered_world

        rendered = rendered_world(world, n_frames=frames, width_px=args.width, height_px=args.height)
        out = export_bag(rendered, Path(args.dir), args.format)
    print(f"wrote {frames} frames of {world.name!r} ({len(world.furniture())} objects) and its ground truth to {out}")
    seen = survey(world)
    print(
        f"camera path: {len(world.camera_stations)} station(s), at z={world.camera_height_m:.2f} m; they see "
        f"{seen.coverage:.1%} of the free space ({len(seen.cells_world_m)} cells of {0.2:.1f} m)"
    )


def _world_list(_args) -> None:
    from liftnav.sim.worlds import WORLDS

    print("\n".join(sorted(WORLDS)))


def _play(args) -> None:
    from liftnav.bus import ZenohSettings, open_session
    from liftnav.datasets import open_dataset
    from liftnav.play import play

    # A player comes and goes: with shared memory every receiver would keep its segments.
    settings = ZenohSettings(mode=args.mode, connect=args.connect, listen=args.listen, shared_memory=args.shared_memory)
    if args.tls_dir:  # the layout of deploy/zenoh/make-certs.sh
        tls_dir = Path(args.tls_dir)
        settings = settings.model_copy(
            update={
                "tls_root_ca_certificate": tls_dir / "ca.pem",
                "tls_certificate": tls_dir / f"{args.tls_name}.pem",
                "tls_private_key": tls_dir / f"{args.tls_name}-key.pem",
            }
        )
    session = open_session(settings)
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())  # Ctrl-C stops the stream, no traceback
    try:
        dataset = open_dataset(args.dataset, _camera_overrides(args), args.up_axis, _bag_topics(args))
        published = play(
            session,
            dataset,
            robot_id=args.robot,
            rate_hz=args.rate_hz,
            loops=args.loops,
            stop=stop,
            in_step_with_mapper=args.in_step,
            subscriber_timeout_s=args.wait_for_subscriber_s,
        )
    finally:
        signal.signal(signal.SIGINT, previous)
        session.close()
    if stop.is_set():
        print(f"stopped by Ctrl-C after {published} of {len(dataset) * args.loops} frames", file=sys.stderr)
        raise SystemExit(130)


def _add_bench_outputs(parser, out_what: str, json_help: str) -> None:
    """A benchmark's --log-dir (its services' logs), --out (out_what) and --json, and its runner."""
    name = parser.prog.split()[-1]
    parser.add_argument("--log-dir", default=f"out/logs-bench-{name}")
    parser.add_argument("--out", default=f"out/bench-{name}", help=f"{out_what} ('' for none)")
    parser.add_argument("--json", action="store_true", help=json_help)
    parser.set_defaults(func=_bench)


def _add_bus_arguments(parser) -> None:
    parser.add_argument("--mode", choices=["peer", "client"], default="peer")
    parser.add_argument("--connect", nargs="*", default=[], help="zenoh endpoints, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--listen", nargs="*", default=[])


def _sim_robot(args) -> None:
    import json

    import numpy as np

    from liftnav.bus import ZenohSettings, open_session
    from liftnav.robot_description import RobotFleet
    from liftnav.sim.robot import SimRobot, SimRobotSettings
    from liftnav.sim.world_edits import load_script
    from liftnav.sim.worlds import build_world

    settings = SimRobotSettings(
        robot_id=args.robot, rate_hz=args.rate_hz, width_px=args.width, height_px=args.height,
        camera_pitch_rad=float(np.deg2rad(args.pitch_deg)), look_around_turns=args.look_around_turns,
        look_around_rise_m=args.look_around_rise_m, arrival_tolerance_m=args.arrival_tolerance_m,
        robot=RobotFleet().description_for(args.robot),
    )  # fmt: skip
    script = load_script(Path(args.script)) if args.script else ()
    world = build_world(args.world, up_axis=None if args.up_axis == "auto" else args.up_axis)
    robot = SimRobot(world, settings, script=script)
    session = open_session(ZenohSettings(mode=args.mode, connect=args.connect, listen=args.listen))
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    timer = threading.Timer(args.seconds, stop.set) if args.seconds else None
    try:
        print(f"simulated robot {args.robot} in {args.world}; Ctrl-C stops", flush=True)
        if timer is not None:
            timer.start()
        robot.run(session, stop)
    finally:
        if timer is not None:
            timer.cancel()
        signal.signal(signal.SIGINT, previous)
        session.close()
    print(json.dumps(robot.status()))


def _record(args) -> None:
    from liftnav.bus import ZenohSettings, open_session
    from liftnav.record import Recorder

    session = open_session(ZenohSettings(mode=args.mode, connect=args.connect, listen=args.listen))
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        recorder = Recorder(session, args.robot, Path(args.out), live_port=args.live)
        live = f"; Foxglove live on ws://127.0.0.1:{args.live}" if args.live else ""
        print(f"recording {args.robot} to {args.out}{live}; Ctrl-C stops", flush=True)
        stop.wait(args.seconds)
        counts = recorder.close()
    finally:
        signal.signal(signal.SIGINT, previous)
        session.close()
    print(f"wrote {args.out}: " + ", ".join(f"{v} {k.replace('_', ' ')}" for k, v in counts.items()))


def _dataset_service_env(args, robot: str, source: Path) -> dict[str, dict[str, str]]:
    """Mapper bounds that hold what the recording's depth reaches (said on stdout), unless
    MAPPER_BOUNDS_MIN_M / MAX_M are set: the default -10..10 m would cut a larger floor."""
    import json
    import os

    import numpy as np

    from liftnav.datasets import open_dataset
    from liftnav.datasets.extent import depth_extent_m
    from liftnav.depth_range import DEPTH_MAX_M

    if "MAPPER_BOUNDS_MIN_M" in os.environ or "MAPPER_BOUNDS_MAX_M" in os.environ:
        print(f"{robot}: mapper bounds from MAPPER_BOUNDS_MIN_M / MAX_M, as set", flush=True)
        return {}
    frames = open_dataset(source, _camera_overrides(args), args.up_axis, _bag_topics(args))
    depth_max_m = float(os.environ.get("MAPPER_DEPTH_MAX_M", DEPTH_MAX_M))  # what the mapper will fuse
    low, high = (np.round(corner, 2).tolist() for corner in depth_extent_m(frames, depth_max_m))
    print(f"{robot}: mapper bounds from the data's depth: {low} .. {high} m "
          "(set MAPPER_BOUNDS_MIN_M / MAX_M to choose them)", flush=True)  # fmt: skip
    bounds = {"MAPPER_BOUNDS_MIN_M": json.dumps(low), "MAPPER_BOUNDS_MAX_M": json.dumps(high)}
    return {"mapper": bounds}


def _fleet(args) -> dict[str, tuple[Path, dict]]:
    """robot -> (dataset directory, or with --sim-robot the World it flies in; its services'
    settings) from --world/--dataset and --robot."""
    from liftnav.sim.cache import rendered_world, world_service_env

    sources = args.dataset or args.world or ["demo"]
    robots = args.robot or [f"robot{i + 1}" for i in range(len(sources))]
    if len(robots) != len(sources):
        raise ValueError(f"give one --robot per world or dataset: {len(robots)} robots for {len(sources)} sources")
    if len(set(robots)) != len(robots):
        raise ValueError(f"robot names must differ: {robots}")
    if args.dataset:
        if args.sim_robot:
            raise ValueError("--sim-robot flies a simulated robot in a world: give --world, not --dataset")
        return {
            robot: (Path(source), _dataset_service_env(args, robot, Path(source)))
            for robot, source in zip(robots, sources)
        }
    from liftnav.sim.worlds import build_world

    fleet = {}
    for robot, name in zip(robots, sources):  # a world folder's mesh may say its up axis: --up-axis
        world = build_world(name, up_axis=None if args.up_axis == "auto" else args.up_axis)
        fleet[robot] = (world if args.sim_robot else rendered_world(world), world_service_env(world))
    return fleet


def _robot_stream(args, session, robot: str, source, stop: threading.Event):
    """(the thread that feeds a robot's services until stop, its SimRobot or None): its simulated
    robot (--sim-robot), or a player of its world's rendered frames or its dataset."""
    from liftnav.datasets import open_dataset
    from liftnav.play import play
    from liftnav.robot_description import RobotFleet
    from liftnav.sim.robot import SimRobot, SimRobotSettings

    if args.sim_robot:
        description = RobotFleet().description_for(robot)  # ROBOT_*, as the services read them
        sim = SimRobot(source, SimRobotSettings(robot_id=robot, rate_hz=args.rate_hz, robot=description))
        return threading.Thread(target=sim.run, args=(session, stop), daemon=True, name=f"sim-robot {robot}"), sim
    # a rendered world is z up already; a recording's up axis is --up-axis
    dataset = open_dataset(source, _camera_overrides(args), args.up_axis if args.dataset else "z", _bag_topics(args))
    kwargs = {"robot_id": robot, "rate_hz": args.rate_hz, "loops": args.loops, "stop": stop,
              "in_step_with_mapper": args.in_step}  # fmt: skip
    return threading.Thread(target=play, args=(session, dataset), kwargs=kwargs, daemon=True), None


def _up(args) -> None:
    import json
    import os

    from liftnav.service_registry import default_services, services
    from liftnav.stack import LocalStack

    on_demand = sorted(name for name, s in services().items() if s.on_demand)
    unknown = sorted(set(args.with_services or ()) - set(on_demand))
    if unknown:
        raise ValueError(f"--with takes the on-demand services ({', '.join(on_demand)}), not {', '.join(unknown)}")
    fleet = _fleet(args)
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    with LocalStack(
        robots={robot: env for robot, (_, env) in fleet.items()},
        http_port=args.port,
        log_dir=Path(args.log_dir),
        state_dir=Path(args.state_dir).resolve() if args.state_dir else None,  # the caller's, not the services' cwd
        topology="router" if args.router else "mesh",
        token=args.token or os.environ.get("LIFTNAV_TOKEN") or None,
        supervise=True,
        services=default_services() + tuple(dict.fromkeys(args.with_services or ())),
        planner_shards=args.planners,
    ) as stack:
        topology = f"router on {stack.endpoint('control')}" if args.router else "peer mesh"
        print(
            f"LiftNav is up: {stack.base_url}/ (robots {', '.join(fleet)}, {topology}); Ctrl-C stops it\n"
            f"  write token (goals):  {stack.token}\n"
            f"  dashboard, read-only: {stack.base_url}/?token={stack.read_token}\n"
            f"  e.g. curl -H 'Authorization: Bearer {stack.token}' -H 'Content-Type: application/json' "
            f'-d \'{{"query": "go to the tv"}}\' {stack.base_url}/v1/robots/{next(iter(fleet))}/goals',
            flush=True,
        )
        streams = {robot: _robot_stream(args, stack.session, robot, src, stop) for robot, (src, _) in fleet.items()}
        for player, _ in streams.values():
            player.start()
        while not stop.wait(0.5):  # the supervisor restarts a service that dies
            pass
        for player, _ in streams.values():
            player.join(timeout=2)
    for robot, (_, sim) in streams.items():  # where each simulated robot ended, and its ground-truth contacts
        if sim is not None:
            print(f"simulated robot {robot}: {json.dumps(sim.status())}")
    print("LiftNav stopped")


def _demo(args) -> None:
    from liftnav.demo import run_demo

    summary = run_demo(Path(args.out), port=args.port)
    print('\n== LiftNav demo: "go to the tv" ==')
    for key, value in summary.items():
        print(f"  {key:22s} {value}")


def _write_or_print(text: str, out: str | None) -> None:
    """A generated deployment file: to `out` (its folder made), or to stdout when none is given."""
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
        print(f"wrote {out}")
    else:
        print(text, end="")


def _deploy_k8s(args) -> None:
    from liftnav.k8s import manifests_yaml

    _write_or_print(
        manifests_yaml(args.robots.split(","), image_prefix=args.image_prefix, storage=args.storage), args.out
    )


def _router_config(args) -> None:
    import json

    from liftnav.bus_acl import router_config

    _write_or_print(json.dumps(router_config(listen=args.listen, certs_dir=args.certs_dir), indent=2) + "\n", args.out)


def _token_new(args) -> None:
    import json
    import os
    import secrets

    from liftnav.tokens import TokenGrant, load_grants

    path = Path(args.file)
    grants = load_grants(path) if path.exists() else []
    if any(g.name == args.name for g in grants):
        raise ValueError(f"{path} already has a token named {args.name!r}")
    token = secrets.token_urlsafe(32)
    grant = TokenGrant(name=args.name, token=token, scope=args.scope, robots=args.robots.split(","))
    rows = [g.model_dump(mode="json") | {"token": g.token.get_secret_value()} for g in (*grants, grant)]
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(descriptor, "w") as file:
        json.dump(rows, file, indent=2)
        file.write("\n")
    print(f"added {args.scope} token {args.name!r} for robots {args.robots} to {path}:\n{token}")


def _detect(args) -> None:
    import importlib

    importlib.import_module("services.detector.check_model").run(args)  # the detector's own tool


def _bench(args) -> None:
    import importlib

    importlib.import_module(f"benchmarks.{args.bench_command}").run(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="liftnav", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    world = commands.add_parser("world", help="synthetic worlds").add_subparsers(dest="world_command", required=True)
    export = world.add_parser("export", help="render a world as a Replica-layout dataset with ground truth")
    export.add_argument("name")
    export.add_argument("dir")
    export.add_argument("--frames", type=int, default=None, help="the world's own default if unset")
    export.add_argument("--width", type=int, default=320)
    export.add_argument("--height", type=int, default=240)
    _add_up_axis_argument(export, WORLD_FOLDER_UP_HELP)
    export.add_argument(
        "--format",
        choices=["replica", "mcap", "sqlite3", "bag"],
        default="replica",
        help="replica: NICE-SLAM's folder layout (default); mcap / sqlite3: a rosbag2; bag: ROS 1",
    )
    export.set_defaults(func=_world_export)
    world.add_parser("list", help="the built-in worlds").set_defaults(func=_world_list)

    sim = commands.add_parser("sim", help="simulated robots").add_subparsers(dest="sim_command", required=True)
    robot = sim.add_parser(
        "robot", help="a simulated robot in a world: flies its trajectories, publishes RGB-D and pose at 10 Hz"
    )
    robot.add_argument("--world", default="demo", help="a built-in world, procedural:SEED, or a world folder")
    robot.add_argument("--robot", default="robot1")
    robot.add_argument("--rate-hz", type=_positive_float, default=10.0)
    robot.add_argument("--width", type=_positive_int, default=320)
    robot.add_argument("--height", type=_positive_int, default=240)
    robot.add_argument("--pitch-deg", type=float, default=-20.0, help="the camera's pitch (negative: looking down)")
    robot.add_argument("--look-around-turns", type=float, default=1.0, help="turns in place at the start (0: none)")
    robot.add_argument("--look-around-rise-m", type=float, default=0.3, help="how far it rises while it looks around")
    robot.add_argument("--arrival-tolerance-m", type=_positive_float, default=0.15,
                       help="arrived: at rest this close to the end of the goal's trajectory")  # fmt: skip
    robot.add_argument("--seconds", type=_positive_float, default=None, help="stop after this long (default: Ctrl-C)")
    robot.add_argument(
        "--script", default=None, help="a JSON list of world edits to make as it runs (liftnav/sim/world_edits.py)"
    )
    _add_up_axis_argument(robot, "a world folder's up axis (auto: its world.json says, else z)")
    _add_bus_arguments(robot)
    robot.set_defaults(func=_sim_robot)

    playback = commands.add_parser("play", help="publish a dataset's frames and poses on the bus")
    playback.add_argument("dataset")
    playback.add_argument("--robot", default="robot1")
    playback.add_argument("--rate-hz", type=float, default=10.0)
    playback.add_argument("--loops", type=int, default=1)
    playback.add_argument("--in-step", action="store_true", help=IN_STEP_HELP)
    _add_camera_arguments(playback)
    _add_up_axis_argument(playback, RECORDING_UP_HELP)
    _add_bag_arguments(playback)
    playback.add_argument(
        "--wait-for-subscriber-s",
        type=float,
        default=10.0,
        help="the first frame waits this long for a subscriber of the robot's frames (0: start at once)",
    )
    _add_bus_arguments(playback)
    playback.add_argument("--tls-dir", default="", help="mutual TLS: ca.pem, NAME.pem and NAME-key.pem are here")
    playback.add_argument("--tls-name", default="player", help="the certificate to use (the ACL's subject)")
    playback.add_argument(
        "--shared-memory",
        action="store_true",
        help="publish through Zenoh shared memory (faster on one machine, but every receiver keeps this run's "
        "segments mapped after it ends)",
    )
    playback.set_defaults(func=_play)

    record = commands.add_parser("record", help="a robot's session from the bus as MCAP with Foxglove schemas")
    record.add_argument("--robot", default="robot1")
    record.add_argument("--out", required=True, help="the .mcap file to write")
    record.add_argument("--seconds", type=_positive_float, default=None, help="stop after this long (default: Ctrl-C)")
    record.add_argument("--live", type=_positive_int, default=None, help="also serve Foxglove live on this port")
    _add_bus_arguments(record)
    record.set_defaults(func=_record)

    up = commands.add_parser("up", help="run every service locally, play a world or dataset, serve REST")
    source = up.add_mutually_exclusive_group()
    source.add_argument("--world", action="append", help="a world per robot (repeat for a fleet); default demo")
    source.add_argument("--dataset", action="append", help="a dataset per robot (repeat for a fleet)")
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
    _add_camera_arguments(up)
    _add_up_axis_argument(up, f"{RECORDING_UP_HELP}; {WORLD_FOLDER_UP_HELP}")
    _add_bag_arguments(up)
    up.add_argument("--log-dir", default="out/logs")
    up.add_argument("--state-dir", default="out/state", help="map snapshots, resumed at the next start ('' for none)")
    up.add_argument(
        "--token", help="the gateway's write token (default: $LIFTNAV_TOKEN, else a new one, printed at start)"
    )
    up.add_argument(
        "--router",
        action="store_true",
        help="the deployment's topology: a Python router session in place of zenohd, every service its client",
    )
    up.set_defaults(func=_up)

    bus = commands.add_parser("bus", help="the deployment's bus").add_subparsers(dest="bus_command", required=True)
    router = bus.add_parser("router-config", help="zenohd's config: mutual TLS and the access-control list")
    router.add_argument("--listen", default="tls/0.0.0.0:7447")
    router.add_argument("--certs-dir", default="/etc/zenoh/certs", help="where the router finds its certificates")
    router.add_argument("--out", default="", help="file to write (default: print it)")
    router.set_defaults(func=_router_config)

    deploy = commands.add_parser("deploy", help="deployment files").add_subparsers(dest="deploy_command", required=True)
    k8s = deploy.add_parser("k8s", help="Kubernetes manifests for zenohd and every service, from the service registry")
    k8s.add_argument("--robots", default="robot1", help="comma-separated: a mapper and a lifter (...) for each")
    k8s.add_argument("--image-prefix", default="liftnav/", help="images are PREFIX<service>:latest")
    k8s.add_argument("--storage", default="5Gi", help="each stateful service's volume claim")
    k8s.add_argument("--out", default=None, help="write here (default: stdout)")
    k8s.set_defaults(func=_deploy_k8s)
    token = commands.add_parser("token", help="gateway tokens").add_subparsers(dest="token_command", required=True)
    new = token.add_parser("new", help="add a new random token to a gateway tokens file (GATEWAY_TOKENS_FILE)")
    new.add_argument("--name", required=True, help="who holds it")
    new.add_argument("--scope", choices=["read", "write"], default="read")
    new.add_argument("--robots", default="*", help="comma-separated robot ids it may touch, '*' for all")
    new.add_argument("--file", default="deploy/gateway-tokens.json")
    new.set_defaults(func=_token_new)

    detect = commands.add_parser("detect", help="a detector checked on pictures (the pretrained one unless --model)")
    detect.add_argument("images", nargs="+", help="pictures (any format OpenCV reads)")
    detect.add_argument(
        "--model", default="", help="an ONNX detector: Ultralytics (detect/seg, raw or end-to-end) or CenterNet; "
        "default: the pretrained MB3-CenterNet (models/centernet_mb3_coco.onnx)"
    )  # fmt: skip
    detect.add_argument("--labels", default="", help="comma-separated classes to keep (default: every class)")
    detect.add_argument("--names", default="", help="class names file, over the model's metadata")
    detect.add_argument(
        "--conf", type=_positive_float, default=None, help="confidence threshold (YOLO 0.25, CenterNet its metadata's)"
    )
    detect.add_argument("--input-size", type=_positive_int, default=None, help="square input size, over the model's")
    detect.add_argument("--runtime", choices=["onnxruntime", "opencv-dnn"], default="onnxruntime")
    detect.add_argument("--out", default="", help="overlay picture (a folder when several images are given)")
    detect.add_argument("--json", action="store_true")
    detect.set_defaults(func=_detect)

    bench = commands.add_parser("bench", help="benchmarks that print figures").add_subparsers(
        dest="bench_command", required=True
    )
    mapper = bench.add_parser("mapper", help="mapper throughput, memory and accuracy on a rendered world")
    mapper.add_argument("--world", default="demo")
    mapper.add_argument("--frames", type=int, default=150)
    mapper.add_argument("--voxel-size", type=float, default=0.02)
    mapper.add_argument("--width", type=int, default=640)
    mapper.add_argument("--height", type=int, default=480)
    mapper.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    mapper.set_defaults(func=_bench)
    perception = bench.add_parser(
        "perception", help="a recording's registry scored against a user's reference objects, with a picture"
    )
    perception.add_argument("--dataset", required=True, help="a recording LiftNav reads (any layout of liftnav play)")
    perception.add_argument(
        "--reference", required=True, help="JSON reference objects (label, centroid_m in the recording's frame)"
    )
    perception.add_argument("--detector", default="auto", choices=["auto", "sim", "centernet"])
    perception.add_argument("--out", default="out/bench-perception", help="folder for perception.png and .json")
    perception.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    perception.set_defaults(func=_bench)
    lifting = bench.add_parser("lifting", help="lifting precision, recall and centroid error on a rendered world")
    lifting.add_argument("--world", default="demo")
    lifting.add_argument(
        "--worlds", help="comma-separated worlds instead of --world, with a table (crowded: banquet,lecture)"
    )
    lifting.add_argument("--frames", type=int, default=None, help="frames rendered (default: the world's own)")
    lifting.add_argument(
        "--passes", type=_positive_int, default=1, help="replay the stream's lifter inputs this many times (default 1)"
    )
    lifting.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    lifting.set_defaults(func=_bench)
    phrases = bench.add_parser("phrases", help="what people say to name objects, resolved as goal queries are")
    phrases.add_argument("--worlds", help="comma-separated (default: kitchen,hall,procedural:42,banquet)")
    phrases.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    phrases.set_defaults(func=_bench)
    detector = bench.add_parser(
        "detector", help="detector backends (sim, centernet) and the mapper per frame, or a YOLO export's runtimes"
    )
    detector.add_argument("--model", default="", help="an Ultralytics ONNX export: its runtimes side by side")
    detector.add_argument("--dataset", default="", help="without --model: a recording's frames (centernet only)")
    detector.add_argument("--runtimes", default="onnxruntime,opencv-dnn")
    detector.add_argument("--world", default="demo", help="whose rendered colour frames are detected")
    detector.add_argument("--frames", type=_positive_int, default=30)
    detector.add_argument("--width", type=_positive_int, default=640)
    detector.add_argument("--height", type=_positive_int, default=480)
    detector.add_argument("--input-size", type=_positive_int, default=None, help="square input size, over the model's")
    detector.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    detector.set_defaults(func=_bench)
    gateway = bench.add_parser("gateway", help='"go to the tv" REST latency and the dashboard update delay')
    gateway.add_argument("--requests", type=int, default=50)
    gateway.add_argument("--poses", type=int, default=40, help="poses sent for the update-delay probe")
    gateway.add_argument("--log-dir", default="out/logs-bench-gateway")
    gateway.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    gateway.set_defaults(func=_bench)
    load = bench.add_parser("load", help="concurrent goal requests: none lost, 2xx or a clean 429 / 503, memory")
    load.add_argument("--requests", type=int, default=500, help="per round")
    load.add_argument("--rounds", type=int, default=3, help="memory is read after each: growth must stop")
    load.add_argument("--clients", type=int, default=25)
    load.add_argument("--timeout-s", type=float, default=30.0, help="a request unanswered by then is lost")
    load.add_argument("--log-dir", default="out/logs-bench-load")
    load.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    load.set_defaults(func=_bench)
    soak = bench.add_parser(
        "soak", help="the stack for minutes: a reconnecting replay, steady goals, disk faults; leaks, losses, phantoms"
    )
    soak.add_argument("--minutes", type=_positive_float, default=10.0)
    soak.add_argument("--reconnects", type=_positive_int, default=40, help="liftnav play runs, spread over the run")
    soak.add_argument("--goal-rate-hz", type=float, default=1.0, help="0: no goals")
    soak.add_argument("--no-faults", action="store_true", help="leaks alone: inject no faults")
    soak.add_argument("--rate-hz", type=float, default=10.0, help="each replay's frame rate")
    soak.add_argument("--fault-s", type=float, default=20.0, help="how long the read-only and full faults last")
    soak.add_argument("--snapshot-interval-s", type=float, default=20.0, help="the mapper's, for the run")
    soak.add_argument("--state-mb", type=_positive_int, default=256, help="the state folder's tmpfs")
    soak.add_argument("--max-goals", type=_positive_int, default=100, help="goal records the gateway keeps (its bound)")
    soak.add_argument("--out-dir", default="out/soak", help="logs/ and the state folder go here")
    soak.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    soak.set_defaults(func=_bench)
    splat = bench.add_parser("splat", help="the Gaussian splat vs the TSDF's colour on held-out views; render time")
    splat.add_argument("--world", default="demo")
    splat.add_argument("--width", type=_positive_int, default=320)
    splat.add_argument("--height", type=_positive_int, default=240)
    splat.add_argument("--rate-hz", type=_positive_float, default=10.0, help="the stream's frame rate")
    splat.add_argument("--refine-s", type=_positive_float, default=60.0, help="idle refinement after the stream")
    splat.add_argument("--threads", type=_positive_int, default=2, help="the splatter's torch threads")
    splat.add_argument("--out", default="out/bench-splat", help="the picture and the logs ('' for no picture)")
    splat.add_argument("--json", action="store_true", help="also print the figures as one JSON object, last line")
    splat.set_defaults(func=_bench)
    planner = bench.add_parser(
        "planner", help="the paper's planner benchmark (Tables I and II, Figs. 3 and 4), every profile side by side"
    )
    planner.add_argument(
        "--worlds",
        default=None,
        help="comma-separated; procedural:SEED and procedural-floor:SEED[:WxH] too (default: every built-in world)",
    )
    planner.add_argument("--profiles", default="paper,fast")
    planner.add_argument("--scenario", default="A,B,C", help="A, B, C or a list of them (A,B,C)")
    planner.add_argument("--repeats", type=int, default=3)
    planner.add_argument("--pairs", type=int, default=10, help="Scenario A start/goal pairs per world")
    planner.add_argument(
        "--min-pair-distance-m",
        type=float,
        default=2.0,
        help="Scenario A pairs this far apart at least (20: across a floor)",
    )
    planner.add_argument("--seed", type=int, default=0, help="seed of the start/goal sampling")
    planner.add_argument("--budget", type=float, default=5.0, help="time budget per plan, seconds")
    planner.add_argument("--frames", type=int, default=None, help="frames rendered per world (its default if unset)")
    planner.add_argument("--out", default="out/bench-planner", help="pictures, results.csv and tables.md ('' for none)")
    planner.add_argument("--json", action="store_true", help="also print the summary as one JSON object, last line")
    planner.set_defaults(func=_bench)

    scale = bench.add_parser(
        "scale", help="floor-scale worlds (mapper and planner figures per world), a fleet, planner replicas"
    )
    scale.add_argument("--worlds", default="procedural-floor:1:20x15,procedural-floor:2:30x20", help="comma-separated")
    scale.add_argument("--pairs", type=int, default=20, help="start/goal pairs per world")
    scale.add_argument("--min-pair-distance-m", type=float, default=20.0, help="pairs this far apart at least")
    scale.add_argument("--fleet-robots", type=int, default=5, help="robots of the fleet, their own worlds (0: none)")
    scale.add_argument("--fleet-rate-hz", type=float, default=5.0, help="each robot's RGB-D rate")
    scale.add_argument("--fleet-s", type=float, default=60.0, help="seconds the fleet streams")
    scale.add_argument("--replica-robots", type=int, default=4, help="robots sharing the planners (0: no replicas)")
    scale.add_argument("--replica-queries", type=int, default=10, help="plan queries per robot, per planner count")
    _add_bench_outputs(scale, "the planner's pictures", "also print the figures as one JSON object, last line")
    mission = bench.add_parser(
        "mission", help="a simulated robot sent to seen and out-of-view objects: arrivals, GT collisions, path lengths"
    )
    mission.add_argument("--worlds", type=lambda text: text.split(","), default=None,
                         help="comma-separated (default: the 7 built-in worlds and procedural:1..3)")  # fmt: skip
    mission.add_argument("--missions", type=_positive_int, default=4, help="missions per world")
    mission.add_argument("--time-scale", type=_positive_float, default=2.0, help="the robot's clock over the wall's")
    _add_bench_outputs(mission, "a picture per world", "the figures as JSON instead of the table")

    demo = commands.add_parser("demo", help='"go to the tv" on the demo world, with a summary and a picture')
    demo.add_argument("--out", default="out")
    demo.add_argument("--port", type=int, default=None, help="gateway port (default: a free one)")
    demo.set_defaults(func=_demo)
    return parser


def main(argv: list[str] | None = None) -> None:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except (ValueError, TimeoutError, RuntimeError) as exc:
        print(f"liftnav: {exc}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
