"""liftnav demo: "go to the tv" on the demo world."""

from pathlib import Path


def _demo(args) -> None:
    from liftnav_tools.demo import run_demo

    summary = run_demo(Path(args.out), port=args.port)
    print('\n== LiftNav demo: "go to the tv" ==')
    for key, value in summary.items():
        print(f"  {key:22s} {value}")


def add_to(commands) -> None:
    demo = commands.add_parser("demo", help='"go to the tv" on the demo world, with a summary and a picture')
    demo.add_argument("--out", default="out")
    demo.add_argument("--port", type=int, default=None, help="gateway port (default: a free one)")
    demo.set_defaults(func=_demo)
