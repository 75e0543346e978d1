"""ROS 2 bridge settings, from ROS2BRIDGE_* environment variables. Topic and frame defaults are
a RealSense camera's (realsense2_camera with align_depth) on a Nav2 robot."""

from typing import Annotated, Literal

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from liftnav.bus_settings import ZenohSettings


class Ros2BridgeSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="ROS2BRIDGE_", env_nested_delimiter="__")

    robot_id: str = Field("robot1", description="the LiftNav robot this ROS 2 robot is")
    zenoh: ZenohSettings = ZenohSettings()  # LiftNav's bus
    ros_zenoh: ZenohSettings | None = Field(
        None, description="the robot's Zenoh router (rmw_zenoh's, or zenoh-bridge-ros2dds'); none: LiftNav's bus"
    )
    mode: Literal["rmw_zenoh", "ros2dds"] = "rmw_zenoh"
    domain_id: Annotated[int, Field(ge=0, le=232)] = 0
    namespace: str = Field("", description="rmw_zenoh: the robot's ROS namespace; ros2dds: the bridge's namespace")
    distro: Literal["humble", "iron", "jazzy", "kilted", "lyrical"] = "jazzy"
    rgb_topic: str = "/camera/color/image_raw"
    rgb_compressed: bool = Field(False, description="the colour topic is sensor_msgs/CompressedImage")
    depth_topic: str = "/camera/aligned_depth_to_color/image_raw"
    camera_info_topic: str = "/camera/color/camera_info"
    tf_topic: str = "/tf"
    tf_static_topic: str = "/tf_static"
    odom_topic: str = Field("", description="poses from nav_msgs/Odometry (composed with /tf_static) instead of /tf")
    world_frame: str = "map"
    odom_frame: str = Field(
        "odom",
        description="a jump of world_frame -> odom_frame in /tf (a SLAM system closed a loop) corrects the poses "
        "forwarded since the last one (liftnav/ros/map_odom.py); '' : not watched",
    )
    keyframe_path_topic: str = Field(
        "",
        description="nav_msgs/Path of a SLAM system's corrected keyframe poses of base_frame (RTAB-Map's mapPath, "
        "ORB-SLAM3's keyframe trajectory): each one received corrects the frames at its stamps; '' : none",
    )
    base_frame: str = Field("base_link", description="the frame whose poses keyframe_path_topic gives")
    jump_m: Annotated[float, Field(gt=0)] = 0.02  # a map -> odom change larger than this between two samples ...
    jump_deg: Annotated[float, Field(gt=0)] = 0.5  # ... or than this is a jump
    camera_frame: str = Field("camera_color_optical_frame", description="'' : the colour image's frame_id")
    sim_instance_topic: str = Field("/liftnav/sim/instance", description="the simulator's instance ids (sim detector)")
    sim_instance_labels_topic: str = "/liftnav/sim/instance_labels"
    pair_tolerance_ms: Annotated[float, Field(gt=0)] = 20.0
    pose_wait_ms: Annotated[float, Field(gt=0)] = 500.0  # a frame waits this long for its tf before it is dropped
    path_topic: str = "/liftnav/path"
    objects_topic: str = "/liftnav/objects"
    objects3d_topic: str = Field(
        "/liftnav/objects3d", description="the registry as vision_msgs/Detection3DArray, latched; '' : none"
    )
    action_name: str = Field(
        "/liftnav/navigate_to_object",
        description="the liftnav_interfaces/action/NavigateToObject action served (goals go through the gateway); "
        "'' : none",
    )
    map_topic: str = "/liftnav/map"
    map_slice_z_m: float | None = Field(None, description="height of the OccupancyGrid's slice; none: the camera's")
