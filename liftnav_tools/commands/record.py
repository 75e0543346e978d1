"""liftnav record: a robot's session from the bus as MCAP."""

import signal
import threading
from pathlib import Path

from liftnav_tools.commands.arguments import add_bus_arguments, positive_float, positive_int


def _record(args) -> None:
    from liftnav.bus import ZenohSettings, open_session
    from liftnav_tools.record import Recorder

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


def add_to(commands) -> None:
    record = commands.add_parser("record", help="a robot's session from the bus as MCAP with Foxglove schemas")
    record.add_argument("--robot", default="robot1")
    record.add_argument("--out", required=True, help="the .mcap file to write")
    record.add_argument("--seconds", type=positive_float, default=None, help="stop after this long (default: Ctrl-C)")
    record.add_argument("--live", type=positive_int, default=None, help="also serve Foxglove live on this port")
    add_bus_arguments(record)
    record.set_defaults(func=_record)
