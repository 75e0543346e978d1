#!/usr/bin/env python3
"""A ground robot driven by Nav2 goes to "the tv": LiftNav finds it and plans the approach
(liftnav_interfaces/action/NavigateToObject, served by LiftNav's ROS 2 bridge), Nav2 drives there
(nav2_msgs/action/NavigateToPose to the result's goal_pose).

LiftNav hands its own trajectory over to the robot (/liftnav/path); a robot that Nav2 drives does not
fly it, so once it is handed over this script cancels LiftNav's goal (its result, `canceled`, still
holds the approach pose, facing the object) and sends that pose to Nav2.

    colcon build --packages-select liftnav_interfaces   # ros/liftnav_interfaces, in your workspace
    source install/setup.bash
    python3 go_to_object_with_nav2.py "the tv"
"""

import sys

import rclpy
from liftnav_interfaces.action import NavigateToObject
from nav2_msgs.action import NavigateToPose
from rclpy.action import ActionClient
from rclpy.node import Node


class GoToObject(Node):
    def __init__(self) -> None:
        super().__init__("go_to_object")
        self.liftnav = ActionClient(self, NavigateToObject, "/liftnav/navigate_to_object")
        self.nav2 = ActionClient(self, NavigateToPose, "navigate_to_pose")

    def approach_pose(self, query: str):
        """LiftNav's approach pose for the query (a PoseStamped in map), or None with the reason logged."""
        self.liftnav.wait_for_server()
        handed_over = []

        def on_feedback(message) -> None:
            feedback = message.feedback
            left = feedback.distance_remaining_m
            self.get_logger().info(f"LiftNav: {feedback.status} ({feedback.label}, {left:.2f} m left)")
            if feedback.status in ("handed_over", "executing"):
                handed_over.append(True)

        goal = NavigateToObject.Goal(query=query)
        sent = self.liftnav.send_goal_async(goal, feedback_callback=on_feedback)
        rclpy.spin_until_future_complete(self, sent)
        handle = sent.result()
        if not handle.accepted:
            self.get_logger().error("LiftNav rejected the goal (see the bridge's log)")
            return None
        result_future = handle.get_result_async()
        while not handed_over and not result_future.done():
            rclpy.spin_once(self, timeout_sec=0.1)
        if not result_future.done():
            rclpy.spin_until_future_complete(self, handle.cancel_goal_async())  # Nav2 drives, not LiftNav
        rclpy.spin_until_future_complete(self, result_future)
        result = result_future.result().result
        if result.outcome not in ("arrived", "canceled") or not result.goal_id:
            self.get_logger().error(f"LiftNav: {result.outcome} {result.reason}: {result.message}")
            return None
        frame = result.goal_pose.header.frame_id
        self.get_logger().info(f"LiftNav: {result.label} (object {result.object_id}), its approach pose in {frame}")
        return result.goal_pose

    def drive(self, pose) -> bool:
        self.nav2.wait_for_server()
        sent = self.nav2.send_goal_async(NavigateToPose.Goal(pose=pose))
        rclpy.spin_until_future_complete(self, sent)
        if not sent.result().accepted:
            self.get_logger().error("Nav2 rejected the pose")
            return False
        result_future = sent.result().get_result_async()
        rclpy.spin_until_future_complete(self, result_future)
        code = result_future.result().result.error_code
        self.get_logger().info(f"Nav2: error code {code}")
        return code == 0


def main() -> int:
    rclpy.init()
    node = GoToObject()
    try:
        pose = node.approach_pose(sys.argv[1] if len(sys.argv) > 1 else "the tv")
        return 0 if pose is not None and node.drive(pose) else 1
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
