"""liftnav world: worlds: export one as a dataset, list them."""

from pathlib import Path

from liftnav_tools.commands.arguments import WORLD_FOLDER_UP_HELP, add_up_axis_argument


def _world_export(args) -> None:
    from liftnav_tools.sim.export import export_world
    from liftnav_tools.sim.stations import survey
    from liftnav_tools.sim.worlds import build_world

    world = build_world(args.name, up_axis=None if args.up_axis == "auto" else args.up_axis)
    frames = args.frames or world.camera_frames
    if args.format == "replica":
        out = export_world(world, Path(args.dir), n_frames=frames, width_px=args.width, height_px=args.height)
    else:
        from liftnav_tools.sim.bag_export import export_bag
        from liftnav_tools.sim.cache import rendered_world

        rendered = rendered_world(world, n_frames=frames, width_px=args.width, height_px=args.height)
        out = export_bag(rendered, Path(args.dir), args.format)
    print(f"wrote {frames} frames of {world.name!r} ({len(world.furniture())} objects) and its ground truth to {out}")
    seen = survey(world)
    print(
        f"camera path: {len(world.camera_stations)} station(s), at z={world.camera_height_m:.2f} m; they see "
        f"{seen.coverage:.1%} of the free space ({len(seen.cells_world_m)} cells of {0.2:.1f} m)"
    )


def _world_list(_args) -> None:
    from liftnav_tools.sim.worlds import WORLDS

    print("\n".join(sorted(WORLDS)))


def add_to(commands) -> None:
    world = commands.add_parser("world", help="synthetic worlds").add_subparsers(dest="world_command", required=True)
    export = world.add_parser("export", help="render a world as a Replica-layout dataset with ground truth")
    export.add_argument("name")
    export.add_argument("dir")
    export.add_argument("--frames", type=int, default=None, help="the world's own default if unset")
    export.add_argument("--width", type=int, default=320)
    export.add_argument("--height", type=int, default=240)
    add_up_axis_argument(export, WORLD_FOLDER_UP_HELP)
    export.add_argument(
        "--format",
        choices=["replica", "mcap", "sqlite3", "bag"],
        default="replica",
        help="replica: NICE-SLAM's folder layout (default); mcap / sqlite3: a rosbag2; bag: ROS 1",
    )
    export.set_defaults(func=_world_export)
    world.add_parser("list", help="the built-in worlds").set_defaults(func=_world_list)
