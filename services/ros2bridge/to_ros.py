"""LiftNav's messages as ROS 2 messages: a trajectory as nav_msgs/Path, the lifted objects as
visualization_msgs/MarkerArray (a box and a label each) and as vision_msgs/Detection3DArray, a map
slice as nav_msgs/OccupancyGrid."""

import numpy as np

from liftnav.map_grid import RobotMap
from liftnav.messages import MapSlices, ObjectList, Trajectory
from liftnav.ros import vision_msgs
from liftnav.ros.messages import ROS2, build, header

PATH, MARKERS, GRID = "nav_msgs/msg/Path", "visualization_msgs/msg/MarkerArray", "nav_msgs/msg/OccupancyGrid"
DETECTIONS_3D = vision_msgs.DETECTIONS_3D
vision_msgs.register(ROS2)
OCCUPANCY = {MapSlices.UNKNOWN: -1, MapSlices.FREE: 0, MapSlices.OCCUPIED: 100}


def _point(xyz):
    return build(ROS2, "geometry_msgs/msg/Point", x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def _quaternion(yaw_rad: float = 0.0):
    return build(
        ROS2, "geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=float(np.sin(yaw_rad / 2)), w=float(np.cos(yaw_rad / 2))
    )


def _pose(xyz, yaw_rad: float = 0.0):
    return build(ROS2, "geometry_msgs/msg/Pose", position=_point(xyz), orientation=_quaternion(yaw_rad))


def path(trajectory: Trajectory, frame_id: str, start_ns: int):
    """Each point a PoseStamped stamped start + its time, facing along the path (yaw)."""
    points, times = trajectory.points_world_m.to_array(), trajectory.times_s.to_array()
    step = np.diff(points[:, :2], axis=0, append=points[-1:, :2] + (points[-1:, :2] - points[-2:-1, :2]))
    yaws = np.arctan2(step[:, 1], step[:, 0])
    poses = [
        build(
            ROS2,
            "geometry_msgs/msg/PoseStamped",
            header=header(ROS2, start_ns + int(t * 1e9), frame_id),
            pose=_pose(p, yaw),
        )  # fmt: skip
        for p, t, yaw in zip(points, times, yaws)
    ]
    return build(ROS2, PATH, header=header(ROS2, start_ns, frame_id), poses=poses)


def _colour(r, g, b, a=1.0):
    return build(ROS2, "std_msgs/msg/ColorRGBA", r=float(r), g=float(g), b=float(b), a=float(a))


def _marker(stamp_ns, frame_id, marker_id, kind, position, scale, colour, text=""):
    duration = build(ROS2, "builtin_interfaces/msg/Duration", sec=0, nanosec=0)
    return build(
        ROS2,
        "visualization_msgs/msg/Marker",
        header=header(ROS2, stamp_ns, frame_id),
        ns="liftnav",
        id=marker_id,
        type=kind,
        action=0,  # ADD
        pose=_pose(position),
        scale=build(ROS2, "geometry_msgs/msg/Vector3", x=float(scale[0]), y=float(scale[1]), z=float(scale[2])),
        color=colour,
        lifetime=duration,
        frame_locked=False,
        points=[],
        colors=[],
        texture_resource="",
        texture=build(
            ROS2, "sensor_msgs/msg/CompressedImage", header=header(ROS2, 0, ""), format="", data=np.zeros(0, np.uint8)
        ),
        uv_coordinates=[],
        text=text,
        mesh_resource="",
        mesh_file=build(ROS2, "visualization_msgs/msg/MeshFile", filename="", data=np.zeros(0, np.uint8)),
        mesh_use_embedded_materials=False,
    )


CUBE, TEXT_VIEW_FACING, DELETEALL = 1, 9, 3


def markers(objects: ObjectList, frame_id: str, stamp_ns: int):
    """A DELETEALL first (objects merged or faded disappear), then per object a translucent box
    (id 2k) and its label above it (id 2k + 1)."""
    clear = _marker(stamp_ns, frame_id, 0, CUBE, (0, 0, 0), (1, 1, 1), _colour(0, 0, 0, 0))
    clear.action = DELETEALL
    items = [clear]
    for obj in objects.objects:
        lo, hi = np.asarray(obj.aabb_min_world_m), np.asarray(obj.aabb_max_world_m)
        size = np.maximum(hi - lo, 0.01)
        items.append(_marker(stamp_ns, frame_id, 2 * obj.id, CUBE, (lo + hi) / 2, size, _colour(0.1, 0.6, 1.0, 0.4)))
        label = f"{obj.label} #{obj.id}"
        above = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, hi[2] + 0.15)
        items.append(_marker(stamp_ns, frame_id, 2 * obj.id + 1, TEXT_VIEW_FACING, above, (0.2, 0.2, 0.2),
                             _colour(1, 1, 1), label))  # fmt: skip
    return build(ROS2, MARKERS, markers=items)


def occupancy_grid(robot_map: RobotMap, z_m: float, frame_id: str, stamp_ns: int):
    """The map's z slice nearest z_m (clipped into the map): -1 unknown, 0 free, 100 occupied."""
    nz = robot_map.states.shape[2]
    k = int(np.clip(np.floor((z_m - robot_map.origin_world_m[2]) / robot_map.cell_size_m), 0, nz - 1))
    states = robot_map.states[:, :, k]  # (nx, ny)
    values = np.full(states.shape, -1, np.int8)
    for state, value in OCCUPANCY.items():
        values[states == state] = value
    origin = robot_map.origin_world_m.copy()
    origin[2] += (k + 0.5) * robot_map.cell_size_m
    info = build(
        ROS2,
        "nav_msgs/msg/MapMetaData",
        map_load_time=header(ROS2, stamp_ns, "").stamp,
        resolution=float(robot_map.cell_size_m),
        width=int(states.shape[0]),
        height=int(states.shape[1]),
        origin=_pose(origin),
    )
    data = np.ascontiguousarray(values.T).reshape(-1)  # row-major, x fastest
    return build(ROS2, GRID, header=header(ROS2, stamp_ns, frame_id), info=info, data=data)


def detections_3d(objects: ObjectList, frame_id: str, stamp_ns: int):
    """Each object (present or missing) a Detection3D: its label and score as the one hypothesis,
    its box's centre and size (axis-aligned in frame_id), its registry id as `id`."""
    detections = []
    for o in objects.objects:
        low, high = np.asarray(o.aabb_min_world_m, float), np.asarray(o.aabb_max_world_m, float)
        centre = _pose((low + high) / 2)
        hypothesis = build(ROS2, "vision_msgs/msg/ObjectHypothesis", class_id=o.label, score=float(o.score))
        with_pose = build(ROS2, "vision_msgs/msg/ObjectHypothesisWithPose", hypothesis=hypothesis,
                          pose=build(ROS2, "geometry_msgs/msg/PoseWithCovariance", pose=_pose(o.centroid_world_m),
                                     covariance=np.zeros(36)))  # fmt: skip
        size = high - low
        extent = build(ROS2, "geometry_msgs/msg/Vector3", x=float(size[0]), y=float(size[1]), z=float(size[2]))
        box = build(ROS2, "vision_msgs/msg/BoundingBox3D", center=centre, size=extent)
        detections.append(build(ROS2, "vision_msgs/msg/Detection3D", header=header(ROS2, stamp_ns, frame_id),
                                results=[with_pose], bbox=box, id=str(o.id)))  # fmt: skip
    return build(ROS2, DETECTIONS_3D, header=header(ROS2, stamp_ns, frame_id), detections=detections)
