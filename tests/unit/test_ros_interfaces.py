"""RIHS01 type hashes of actions as rosidl computes them (liftnav/ros/interfaces.py), checked on a
standard action whose hashes rosidl generated: example_interfaces/action/Fibonacci, every type
rosidl makes of it (rosidl_generator_c's fibonacci__description.c, Kilted, as published in
hpmicro/hpm_sdk's micro-ROS build), and action_msgs/srv/CancelGoal (its cancel_goal__description.c).
Then LiftNav's own NavigateToObject, from the file colcon builds, as the bridge's keys carry it."""

import pytest
from rosbags.typesys import Stores

from liftnav.ros.interfaces import (
    CANCEL_GOAL,
    NAVIGATE_TO_OBJECT_FILE,
    ActionInterface,
    action_types,
    navigate_to_object,
    rihs01,
)
from services.ros2bridge import wire
from services.ros2bridge.action_server import NavigateToObjectServer

FIBONACCI = "int32 order\n---\nint32[] sequence\n---\nint32[] sequence\n"  # example_interfaces' Fibonacci.action
ROSIDL_FIBONACCI = {  # rosidl's, byte by byte from the generated C
    "": "9508051da1ea4658de144b09bd0690ff3de52104683d847aed764d2915906f51",
    "Goal": "226cb437e4355dcd3e914f930382a3b0cc1da81545bd319ed554e95a03255f51",
    "Result": "fea81394f25aa4502217953f1a021fb750e79c10bbd43f13dd94632da6569649",
    "Feedback": "2b12e37361da6f408d4c85bc24a18de64333f29082f2ca34b5ee33dc4c8b42a9",
    "SendGoal": "d1a57fb2a4afe8c21e34fb10db206f16ce6729b28531141472df92277c55b557",
    "SendGoal_Request": "3d088942b413247db536576f0286768c6be8fcd5d0c9a5d544f359fba090a238",
    "SendGoal_Response": "d8c07bb3d5b766fe4b43159c9a5222af5214e2fcc29229b991d826166c512be1",
    "SendGoal_Event": "d5e5b312dbf847307b0e876c2ecc9d80258e95b0d17f8f7bfc581c4a29c83484",
    "GetResult": "1b0de0d5d29dc955d92f546706568428632771db13ec84c15ec1c1a59f424a57",
    "GetResult_Request": "c8a4f5e7d13b81286ee1043e2ecd084281cecf1ff06aaa799464f5f15479f003",
    "GetResult_Response": "6021dc98ab9b4bbe395e48aa4de81ee5f68eb570f88358affcc648146668b24f",
    "GetResult_Event": "ac4e9cdb954c2e192c9f0753d46f59ab6f0101d5fb5b9542fd8ab2906e40c4d9",
    "FeedbackMessage": "c1de71afd52e49a89c53d8262366884185bc0a02f78ce051c4e46b0a7fe59bb2",
}
ROSIDL_SERVICE_EVENT_INFO = "41bcbbe07a75c9b52bc96bfd5c24d7f0fc0a08c0cb7921b3373c5732345a6f45"
ROSIDL_CANCEL_GOAL = "573d8b0a534451d7bc2ac8c5ffde8ac14b8593b7001175d0cd6516dcbeb8689a"


def test_every_type_of_a_standard_action_hashes_as_rosidl_generated_it():
    fibonacci = ActionInterface("example_interfaces/action/Fibonacci", FIBONACCI, Stores.ROS2_KILTED)
    assert {part: fibonacci.hash(part).removeprefix("RIHS01_") for part in ROSIDL_FIBONACCI} == ROSIDL_FIBONACCI
    # a .msg `char` is uint8 to rosidl (rosbags' own hash of ServiceEventInfo differs: char[16] client_gid)
    assert rihs01(fibonacci.types, "service_msgs/msg/ServiceEventInfo") == f"RIHS01_{ROSIDL_SERVICE_EVENT_INFO}"
    assert rihs01(fibonacci.types, CANCEL_GOAL) == f"RIHS01_{ROSIDL_CANCEL_GOAL}"


def test_an_action_file_with_a_goal_and_no_result_is_refused():
    with pytest.raises(ValueError, match="a goal, a result and a feedback"):
        action_types("pkg/action/Broken", "int32 order\n---\nint32 answer\n")


def test_navigate_to_object_is_the_file_colcon_builds_and_the_bridge_keys_carry_its_hashes():
    interface = navigate_to_object()
    text = NAVIGATE_TO_OBJECT_FILE.read_text()
    assert text.count("\n---\n") == 2 and "string query" in text and "float32 distance_remaining_m" in text
    goal = interface.types.fielddefs[interface.name("Goal")][1]
    assert [name for name, _ in goal] == ["query", "object_id", "use_position", "position", "goal_mode"]
    server = NavigateToObjectServer(None, None, wire.Topics(distro="jazzy"), "robot1", "/liftnav/navigate_to_object",
                                    "map")  # fmt: skip
    keys = {topic.rsplit("/", 1)[1]: server._key(topic, msgtype, hash_) for _, topic, msgtype, hash_, _ in
            server.endpoints()}  # fmt: skip
    assert keys["send_goal"] == (
        "0/liftnav/navigate_to_object/_action/send_goal/liftnav_interfaces::action::dds_::NavigateToObject_SendGoal_/"
        f"{interface.hash('SendGoal')}"
    )
    assert keys["cancel_goal"].endswith(f"/action_msgs::srv::dds_::CancelGoal_/RIHS01_{ROSIDL_CANCEL_GOAL}")
    status_hash = wire.type_hash("action_msgs/msg/GoalStatusArray", "jazzy")
    assert keys["status"].endswith(f"/action_msgs::msg::dds_::GoalStatusArray_/{status_hash}")
    humble = NavigateToObjectServer(None, None, wire.Topics(distro="humble"), "robot1", "/nav", "map")
    assert all(hash_ == wire.HUMBLE_HASH for *_, hash_, _ in humble.endpoints())


def test_the_registry_topic_carries_vision_msgs_own_hash():
    """vision_msgs/msg/Detection3DArray as rosidl hashed it (its detection3_d_array__description.c):
    an rmw_zenoh subscriber's key matches the bridge's."""
    rosidl = "RIHS01_793f5eab9595ac1c0da07873cc859db42eae51f0ee76056db8562515d830e018"
    assert wire.type_hash("vision_msgs/msg/Detection3DArray", "jazzy") == rosidl
