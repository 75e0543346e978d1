"""Arguments and helpers more than one command shares."""

from pathlib import Path

from liftnav_tools.argument_types import positive_float, positive_int

__all__ = ["positive_float", "positive_int"]  # and what is defined here

IN_STEP_HELP = (
    "each frame once the robot's mapper has fused the one before (as fast as it takes them), stamped as a "
    "recording at --rate-hz"
)


RECORDING_UP_HELP = "the recording's up axis; auto: found on the floor in the first frames (default)"
WORLD_FOLDER_UP_HELP = "a world folder's mesh up axis, over its world.json (auto: world.json's, else z)"


def camera_overrides(args):
    from liftnav_tools.datasets import CameraOverrides

    return CameraOverrides(
        intrinsics_file=Path(args.intrinsics) if args.intrinsics else None, depth_scale_per_m=args.depth_scale
    )


def add_camera_arguments(parser) -> None:
    parser.add_argument(
        "--intrinsics",
        default="",
        help="the camera's intrinsics (Open3D's PinholeCameraIntrinsic JSON, NICE-SLAM's cam_params.json, or "
        "width/height/fx/fy/cx/cy), over any file in the dataset's folder or its parent",
    )
    parser.add_argument(
        "--depth-scale", type=positive_float, default=None, help="depth image units per metre, over the layout's own"
    )


def add_up_axis_argument(parser, help_text: str) -> None:
    from liftnav_tools.gravity import UP_AXIS_CHOICES

    parser.add_argument("--up-axis", choices=UP_AXIS_CHOICES, default="auto", help=help_text)


def add_bag_arguments(parser) -> None:
    group = parser.add_argument_group("ROS bags (.bag, .mcap, rosbag2 folders): topics found by type unless named")
    group.add_argument("--rgb", default="", help="colour topic (sensor_msgs/Image or CompressedImage)")
    group.add_argument("--depth", default="", help="depth topic (sensor_msgs/Image 16UC1 mm or 32FC1 m)")
    group.add_argument("--camera-info", default="", help="sensor_msgs/CameraInfo topic")
    group.add_argument("--odom", default="", help="poses from this nav_msgs/Odometry topic instead of /tf")
    group.add_argument("--world-frame", default="map", help="the tf frame poses are given in (default map)")
    group.add_argument("--camera-frame", default="", help="the camera's tf frame (default: the images' frame_id)")
    group.add_argument("--pair-tolerance-ms", type=positive_float, default=20.0, help="colour/depth/pose pairing")


def bag_topics(args):
    from liftnav_tools.datasets import BagTopics

    return BagTopics(
        rgb=args.rgb, depth=args.depth, camera_info=args.camera_info, odom=args.odom, world_frame=args.world_frame,
        camera_frame=args.camera_frame, tolerance_ms=args.pair_tolerance_ms,
    )  # fmt: skip


def add_bus_arguments(parser) -> None:
    parser.add_argument("--mode", choices=["peer", "client"], default="peer")
    parser.add_argument("--connect", nargs="*", default=[], help="zenoh endpoints, e.g. tcp/127.0.0.1:7447")
    parser.add_argument("--listen", nargs="*", default=[])


def write_or_print(text: str, out: str | None) -> None:
    """A generated deployment file: to `out` (its folder made), or to stdout when none is given."""
    if out:
        Path(out).parent.mkdir(parents=True, exist_ok=True)
        Path(out).write_text(text)
        print(f"wrote {out}")
    else:
        print(text, end="")
