"""ROS messages without ROS: building, reading and converting them with rosbags' type stores
(CDR for ROS 2, ROS 1 serialisation for .bag files)."""
