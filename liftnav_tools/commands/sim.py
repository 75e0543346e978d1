"""liftnav sim: a simulated robot on the bus."""

import signal
import threading
from pathlib import Path

from liftnav_tools.commands.arguments import add_bus_arguments, add_up_axis_argument, positive_float, positive_int


def _sim_robot(args) -> None:
    import json

    import numpy as np

    from liftnav.bus import ZenohSettings, open_session
    from liftnav.robot_description import RobotFleet
    from liftnav_tools.sim.pose_drift import DriftParams
    from liftnav_tools.sim.robot import SimRobot, SimRobotSettings
    from liftnav_tools.sim.world_edits import load_script
    from liftnav_tools.sim.worlds import build_world

    settings = SimRobotSettings(
        robot_id=args.robot, rate_hz=args.rate_hz, width_px=args.width, height_px=args.height,
        camera_pitch_rad=float(np.deg2rad(args.pitch_deg)), look_around_turns=args.look_around_turns,
        look_around_rise_m=args.look_around_rise_m, arrival_tolerance_m=args.arrival_tolerance_m,
        robot=RobotFleet().description_for(args.robot),
        drift=None if args.drift_percent is None else DriftParams(percent=args.drift_percent, seed=args.drift_seed),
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


def add_to(commands) -> None:
    sim = commands.add_parser("sim", help="simulated robots").add_subparsers(dest="sim_command", required=True)
    robot = sim.add_parser(
        "robot", help="a simulated robot in a world: flies its trajectories, publishes RGB-D and pose at 10 Hz"
    )
    robot.add_argument("--world", default="demo", help="a built-in world, procedural:SEED, or a world folder")
    robot.add_argument("--robot", default="robot1")
    robot.add_argument("--rate-hz", type=positive_float, default=10.0)
    robot.add_argument("--width", type=positive_int, default=320)
    robot.add_argument("--height", type=positive_int, default=240)
    robot.add_argument("--pitch-deg", type=float, default=-20.0, help="the camera's pitch (negative: looking down)")
    robot.add_argument(
        "--drift-percent",
        type=float,
        default=None,
        help="report poses as a drifting odometry would (this %% of the distance flown), and a SLAM system's "
        "corrections on <robot>/pose/corrections when it comes back to a place (default: its true poses)",
    )
    robot.add_argument("--drift-seed", type=int, default=0, help="the drift's random seed")
    robot.add_argument("--look-around-turns", type=float, default=1.0, help="turns in place at the start (0: none)")
    robot.add_argument("--look-around-rise-m", type=float, default=0.3, help="how far it rises while it looks around")
    robot.add_argument("--arrival-tolerance-m", type=positive_float, default=0.15,
                       help="arrived: at rest this close to the end of the goal's trajectory")  # fmt: skip
    robot.add_argument("--seconds", type=positive_float, default=None, help="stop after this long (default: Ctrl-C)")
    robot.add_argument(
        "--script", default=None, help="JSON list of world edits to make as it runs (liftnav_tools/sim/world_edits.py)"
    )  # fmt: skip
    add_up_axis_argument(robot, "a world folder's up axis (auto: its world.json says, else z)")
    add_bus_arguments(robot)
    robot.set_defaults(func=_sim_robot)
