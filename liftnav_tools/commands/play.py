"""liftnav play: a dataset's frames and poses on the bus."""

import signal
import sys
import threading
from pathlib import Path

from liftnav_tools.commands.arguments import (
    IN_STEP_HELP,
    RECORDING_UP_HELP,
    add_bag_arguments,
    add_bus_arguments,
    add_camera_arguments,
    add_up_axis_argument,
    bag_topics,
    camera_overrides,
)


def _play(args) -> None:
    from liftnav.bus import ZenohSettings, open_session
    from liftnav_tools.datasets import open_dataset
    from liftnav_tools.play import play
    from liftnav_tools.sim.pose_drift import DriftParams

    drift = None if args.drift_percent is None else DriftParams(percent=args.drift_percent, seed=args.drift_seed)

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
        dataset = open_dataset(args.dataset, camera_overrides(args), args.up_axis, bag_topics(args))
        published = play(
            session,
            dataset,
            robot_id=args.robot,
            rate_hz=args.rate_hz,
            loops=args.loops,
            stop=stop,
            in_step_with_mapper=args.in_step,
            subscriber_timeout_s=args.wait_for_subscriber_s,
            drift=drift,
        )
    finally:
        signal.signal(signal.SIGINT, previous)
        session.close()
    if stop.is_set():
        print(f"stopped by Ctrl-C after {published} of {len(dataset) * args.loops} frames", file=sys.stderr)
        raise SystemExit(130)


def add_to(commands) -> None:
    playback = commands.add_parser("play", help="publish a dataset's frames and poses on the bus")
    playback.add_argument("dataset")
    playback.add_argument("--robot", default="robot1")
    playback.add_argument("--rate-hz", type=float, default=10.0)
    playback.add_argument("--loops", type=int, default=1)
    playback.add_argument("--in-step", action="store_true", help=IN_STEP_HELP)
    add_camera_arguments(playback)
    add_up_axis_argument(playback, RECORDING_UP_HELP)
    add_bag_arguments(playback)
    playback.add_argument(
        "--wait-for-subscriber-s",
        type=float,
        default=10.0,
        help="the first frame waits this long for a subscriber of the robot's frames (0: start at once)",
    )
    playback.add_argument(
        "--drift-percent",
        type=float,
        default=None,
        help="report poses as a drifting odometry would, off by this percentage of the distance travelled, and "
        "publish a SLAM system's corrections on <robot>/pose/corrections when the camera comes back to a place "
        "(default: the recording's poses, as they are)",
    )
    playback.add_argument("--drift-seed", type=int, default=0, help="the drift's random seed")
    add_bus_arguments(playback)
    playback.add_argument("--tls-dir", default="", help="mutual TLS: ca.pem, NAME.pem and NAME-key.pem are here")
    playback.add_argument("--tls-name", default="player", help="the certificate to use (the ACL's subject)")
    playback.add_argument(
        "--shared-memory",
        action="store_true",
        help="publish through Zenoh shared memory (faster on one machine, but every receiver keeps this run's "
        "segments mapped after it ends)",
    )
    playback.set_defaults(func=_play)
