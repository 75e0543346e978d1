"""vision_msgs (ROS 2, 4.x: Humble and newer), which rosbags' type stores leave out, from its .msg
files: the registry goes to ROS as a Detection3DArray (services/ros2bridge/to_ros.py)."""

from rosbags.typesys import get_types_from_msg

DEFINITIONS = {
    "vision_msgs/msg/ObjectHypothesis": "string class_id\nfloat64 score",
    "vision_msgs/msg/ObjectHypothesisWithPose": "ObjectHypothesis hypothesis\ngeometry_msgs/PoseWithCovariance pose",
    "vision_msgs/msg/BoundingBox3D": "geometry_msgs/Pose center\ngeometry_msgs/Vector3 size",
    "vision_msgs/msg/Detection3D": "std_msgs/Header header\nObjectHypothesisWithPose[] results\nBoundingBox3D bbox\n"
    "string id",
    "vision_msgs/msg/Detection3DArray": "std_msgs/Header header\nDetection3D[] detections",
}
DETECTIONS_3D = "vision_msgs/msg/Detection3DArray"


def register(store) -> None:
    """Adds the vision_msgs types to a rosbags type store (once)."""
    if DETECTIONS_3D in store.types:
        return
    types = {}
    for name, text in DEFINITIONS.items():
        types |= get_types_from_msg(text, name)
    store.register(types)
