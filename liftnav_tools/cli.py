"""The `liftnav` command: worlds, playback, the embedded stack, the demo, deployment files, benchmarks.

Each subcommand is a module of liftnav_tools/commands, which imports what it uses in its functions:
`liftnav --help` loads no Zenoh, NumPy or Open3D."""

import argparse
import logging
import sys

from liftnav_tools.commands import bench, bus, demo, deploy, detect, play, record, sim, token, up, world


def build_parser(argv: list[str] | None = None) -> argparse.ArgumentParser:
    """The parser; `argv` says which benchmark's arguments to declare (`bench NAME ...`)."""
    parser = argparse.ArgumentParser(prog="liftnav", description=__doc__.splitlines()[0])
    commands = parser.add_subparsers(dest="command", required=True)
    for command in (world, sim, play, record, up, bus, deploy, token, detect):
        command.add_to(commands)
    bench.add_to(commands, sys.argv[1:] if argv is None else argv)
    demo.add_to(commands)
    return parser


def main(argv: list[str] | None = None) -> None:
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    args = build_parser(argv).parse_args(argv)
    try:
        args.func(args)
    except (ValueError, TimeoutError, RuntimeError) as exc:
        print(f"liftnav: {exc}", file=sys.stderr)
        sys.exit(1)


if __name__ == "__main__":
    main()
