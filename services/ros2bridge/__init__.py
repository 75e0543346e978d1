"""The ROS 2 bridge: a robot that runs ROS 2 (rmw_zenoh, or a DDS middleware behind
zenoh-bridge-ros2dds) streams its camera and tf into LiftNav, and sees LiftNav's trajectories,
objects and map as ROS topics."""
