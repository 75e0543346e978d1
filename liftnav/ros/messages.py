"""Building and reading ROS messages the same way in every type store: ROS 2's fields are lower
case (CameraInfo.k), ROS 1's keep the .msg names (CameraInfo.K) and its Header has a seq."""

import dataclasses

import numpy as np
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

ROS2 = get_typestore(Stores.ROS2_HUMBLE)
ROS1 = get_typestore(Stores.ROS1_NOETIC)
if "tf2_msgs/msg/TFMessage" not in ROS1.types:  # rosbags' Noetic store leaves tf2_msgs out
    ROS1.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", "tf2_msgs/msg/TFMessage"))


def field(message, name: str):
    """A field by its ROS 2 name, whichever store the message comes from."""
    for candidate in (name, name.upper()):
        if hasattr(message, candidate):
            return getattr(message, candidate)
    raise AttributeError(f"{type(message).__name__} has no field {name!r}")


def build(store, msgtype: str, **values):
    """An instance of msgtype from store, fields given by their ROS 2 names; a ROS 1 Header's seq is 0."""
    cls = store.types[msgtype]
    exact = {f.name for f in dataclasses.fields(cls)} - {"__msgtype__"}
    if "seq" in exact and "seq" not in values:
        values["seq"] = 0
    named = {}
    for name, value in values.items():  # ROS 1's CameraInfo.K for k; never a constant (Marker.POINTS)
        actual = name if name in exact else name.upper() if name.upper() in exact else None
        if actual is None:
            raise ValueError(f"{msgtype} has no field {name!r}")
        named[actual] = value
    return cls(**named)


def stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def header(store, stamp: int, frame_id: str):
    sec, nanosec = divmod(int(stamp), 1_000_000_000)
    time = build(store, "builtin_interfaces/msg/Time", sec=sec, nanosec=nanosec)
    return build(store, "std_msgs/msg/Header", stamp=time, frame_id=frame_id)


def transform_stamped(store, stamp: int, parent: str, child: str, parent_from_child: np.ndarray):
    from scipy.spatial.transform import Rotation

    x, y, z, w = Rotation.from_matrix(parent_from_child[:3, :3]).as_quat()
    t = parent_from_child[:3, 3]
    transform = build(
        store,
        "geometry_msgs/msg/Transform",
        translation=build(store, "geometry_msgs/msg/Vector3", x=float(t[0]), y=float(t[1]), z=float(t[2])),
        rotation=build(store, "geometry_msgs/msg/Quaternion", x=float(x), y=float(y), z=float(z), w=float(w)),
    )
    return build(
        store,
        "geometry_msgs/msg/TransformStamped",
        header=header(store, stamp, parent),
        child_frame_id=child,
        transform=transform,
    )


def matrix_of(transform) -> np.ndarray:
    """parent_from_child 4x4 of a geometry_msgs/Transform (or Pose: position and orientation)."""
    from scipy.spatial.transform import Rotation

    t = getattr(transform, "translation", None) or transform.position
    q = getattr(transform, "rotation", None) or transform.orientation
    matrix = np.eye(4)
    norm = np.linalg.norm([q.x, q.y, q.z, q.w])
    if not np.isfinite(norm) or norm < 1e-9:
        raise ValueError("a transform's quaternion is zero or not finite")
    matrix[:3, :3] = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    matrix[:3, 3] = [t.x, t.y, t.z]
    if not np.all(np.isfinite(matrix)):
        raise ValueError("a transform's translation is not finite")
    return matrix
